#include "can/frame.hpp"

#include <gtest/gtest.h>

#include <linux/can.h>

#include "can/error_frame.hpp"

namespace hil::can {
namespace {

TEST(Frame, OurFlagsAreTheKernels) {
  EXPECT_EQ(kSocketCanEffFlag, CAN_EFF_FLAG);
  EXPECT_EQ(kSocketCanRtrFlag, CAN_RTR_FLAG);
  EXPECT_EQ(kSocketCanErrFlag, CAN_ERR_FLAG);
  EXPECT_EQ(kMaxStandardId, CAN_SFF_MASK);
  EXPECT_EQ(kMaxExtendedId, CAN_EFF_MASK);
}

TEST(Frame, MakeDataChecksRanges) {
  const std::array<std::uint8_t, 2> d{0xAB, 0xCD};
  const Frame f = Frame::make_data(0x7FF, d);
  EXPECT_EQ(f.dlc, 2);
  EXPECT_TRUE(f.is_data());
  EXPECT_EQ(f.data[0], 0xAB);
  EXPECT_EQ(f.data[2], 0);
  EXPECT_EQ(f.payload().size(), 2U);
  EXPECT_THROW(Frame::make_data(0x800, d), std::invalid_argument);
  EXPECT_NO_THROW(Frame::make_data(0x800, d, true));
  EXPECT_THROW(Frame::make_data(0x20000000, d, true), std::invalid_argument);
  const std::array<std::uint8_t, 9> nine{};
  EXPECT_THROW(Frame::make_data(1, nine), std::invalid_argument);
}

TEST(Frame, RemoteFrameHasNoPayload) {
  const Frame r = Frame::make_remote(0x123, 8);
  EXPECT_TRUE(r.is_remote());
  EXPECT_EQ(r.dlc, 8);
  EXPECT_TRUE(r.payload().empty());
  EXPECT_THROW(Frame::make_remote(0x123, 9), std::invalid_argument);
  EXPECT_THROW(Frame::make_remote(0x800, 0), std::invalid_argument);
}

TEST(Frame, SocketCanIdCarriesTheFlags) {
  const std::array<std::uint8_t, 1> d{1};
  EXPECT_EQ(Frame::make_data(0x123, d).socketcan_id(), 0x123U);
  EXPECT_EQ(Frame::make_data(0x123, d, true).socketcan_id(), 0x80000123U);
  EXPECT_EQ(Frame::make_remote(0x123, 0).socketcan_id(), 0x40000123U);
  EXPECT_EQ(Frame::make_remote(0x1FFFFFFF, 0, true).socketcan_id(), 0xDFFFFFFFU);
  EXPECT_EQ(Frame::make_error(CAN_ERR_PROT | CAN_ERR_CNT, {}).socketcan_id(),
            0x20000000U | 0x008U | 0x200U);
}

TEST(Frame, SocketCanRoundTrip) {
  const std::array<std::uint8_t, 8> d{1, 2, 3, 4, 5, 6, 7, 8};
  const Frame frames[] = {
      Frame::make_data(0x000, {}),
      Frame::make_data(0x7FF, d),
      Frame::make_data(0x1FFFFFFF, std::span<const std::uint8_t>(d.data(), 3), true),
      Frame::make_data(0x5, d, true),  // a small extended ID stays extended
      Frame::make_remote(0x123, 4),
      Frame::make_remote(0x12345678, 8, true),
      Frame::make_error(CAN_ERR_CRTL | CAN_ERR_CNT, {0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 12, 130}),
  };
  for (const Frame& f : frames) {
    const Frame back = Frame::from_socketcan(f.socketcan_id(), f.dlc, f.data.data());
    EXPECT_EQ(back, f) << std::hex << f.socketcan_id();
  }
}

TEST(Frame, FromSocketCanReadsStructCanFrame) {
  can_frame cf{};
  cf.can_id = 0x18FEF100U | CAN_EFF_FLAG;
  cf.can_dlc = 3;
  cf.data[0] = 0xAA;
  cf.data[2] = 0x55;
  cf.data[5] = 0x77;  // beyond len: must not be copied
  const Frame f = Frame::from_socketcan(cf.can_id, cf.can_dlc, cf.data);
  EXPECT_TRUE(f.extended);
  EXPECT_EQ(f.id, 0x18FEF100U);
  EXPECT_EQ(f.dlc, 3);
  EXPECT_EQ(f.data[0], 0xAA);
  EXPECT_EQ(f.data[2], 0x55);
  EXPECT_EQ(f.data[5], 0);
  // A remote frame's data bytes are ignored.
  const Frame r = Frame::from_socketcan(0x123U | CAN_RTR_FLAG, 2, cf.data);
  EXPECT_TRUE(r.is_remote());
  EXPECT_EQ(r.data[0], 0);
  EXPECT_THROW(Frame::from_socketcan(0x123, 9, cf.data), std::invalid_argument);
}

TEST(Frame, FdLengthsAreTheStandards) {
  // ISO 11898-1:2015 table of DLC to data bytes; the kernel's can_fd_dlc2len agrees.
  const std::uint8_t expected[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (std::uint8_t dlc = 0; dlc < 16; ++dlc) {
    EXPECT_EQ(fd_dlc_to_length(dlc), expected[dlc]) << int(dlc);
    EXPECT_EQ(fd_length_to_dlc(expected[dlc]), dlc) << int(dlc);
    EXPECT_TRUE(is_fd_length(expected[dlc]));
  }
  EXPECT_EQ(fd_length_to_dlc(9), 9);    // rounded up to 12 bytes
  EXPECT_EQ(fd_length_to_dlc(33), 14);  // to 48
  EXPECT_EQ(fd_length_to_dlc(63), 15);
  EXPECT_FALSE(is_fd_length(9));
  EXPECT_FALSE(is_fd_length(65));
  EXPECT_EQ(classical_dlc_to_length(15), 8);
  EXPECT_EQ(classical_dlc_to_length(5), 5);
  EXPECT_EQ(kCanFdBrs, CANFD_BRS);
  EXPECT_EQ(kCanFdEsi, CANFD_ESI);
#ifdef CANFD_FDF
  EXPECT_EQ(kCanFdFdf, CANFD_FDF);
#endif
}

// fd_length_to_dlc is a table: for every length it must be the smallest DLC whose length
// holds it, found here by a search over the 16 DLCs, and 15 above 64.
TEST(Frame, FdLengthToDlcIsTheSmallestDlcThatHoldsTheLength) {
  for (std::size_t length = 0; length <= 80; ++length) {
    std::uint8_t smallest = 15;
    for (std::uint8_t dlc = 0; dlc < 16; ++dlc) {
      if (fd_dlc_to_length(dlc) >= length) {
        smallest = dlc;
        break;
      }
    }
    EXPECT_EQ(fd_length_to_dlc(length), smallest) << length;
    // The failing side: a DLC one smaller does not hold the length.
    if (length > 0 && length <= kMaxFdData) {
      EXPECT_LT(fd_dlc_to_length(static_cast<std::uint8_t>(smallest - 1)), length);
    }
  }
}

TEST(Frame, MakeFdCarriesFlagsAndUpTo64Bytes) {
  std::array<std::uint8_t, 64> d{};
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = static_cast<std::uint8_t>(i + 1);
  const Frame f = Frame::make_fd(0x1ABCDEF0, d, true, true, false);
  EXPECT_TRUE(f.is_fd());
  EXPECT_TRUE(f.brs);
  EXPECT_FALSE(f.esi);
  EXPECT_EQ(f.dlc, 15);
  EXPECT_EQ(f.payload().size(), 64U);
  EXPECT_EQ(f.payload()[63], 64);
  const Frame g = Frame::make_fd(0x123, std::span<const std::uint8_t>(d.data(), 12));
  EXPECT_EQ(g.dlc, 9);
  EXPECT_EQ(g.data[12], 0);  // bytes beyond the payload stay zero
  EXPECT_EQ(g.socketcan_fd_flags(), kCanFdFdf);
  EXPECT_EQ(f.socketcan_fd_flags(), kCanFdFdf | kCanFdBrs);
  // An FD frame of up to 8 bytes is not the classical frame with the same bytes.
  const Frame fd8 = Frame::make_fd(0x123, std::span<const std::uint8_t>(d.data(), 8));
  EXPECT_NE(fd8, Frame::make_data(0x123, std::span<const std::uint8_t>(d.data(), 8)));
  EXPECT_THROW(Frame::make_fd(0x123, std::span<const std::uint8_t>(d.data(), 9)), std::invalid_argument);
  EXPECT_THROW(Frame::make_fd(0x800, std::span<const std::uint8_t>(d.data(), 8)), std::invalid_argument);
}

TEST(Frame, ClassicalDlcAbove8Carries8Bytes) {
  const std::array<std::uint8_t, 8> d{1, 2, 3, 4, 5, 6, 7, 8};
  const Frame f = Frame::make_data_dlc(0x123, 13, d);
  EXPECT_FALSE(f.is_fd());
  EXPECT_EQ(f.dlc, 13);
  EXPECT_EQ(f.payload().size(), 8U);
  EXPECT_NE(f, Frame::make_data(0x123, d));
  EXPECT_EQ(Frame::make_data_dlc(0x123, 8, d), Frame::make_data(0x123, d));
  EXPECT_THROW(Frame::make_data_dlc(0x123, 16, d), std::invalid_argument);
  EXPECT_THROW(Frame::make_data_dlc(0x123, 9, std::span<const std::uint8_t>(d.data(), 7)),
               std::invalid_argument);
  // struct can_frame's len8_dlc.
  EXPECT_EQ(Frame::from_socketcan(0x123, 8, d.data(), 13), f);
  EXPECT_EQ(Frame::from_socketcan(0x123, 8, d.data(), 7), Frame::make_data(0x123, d));
}

TEST(Frame, FromSocketcanFd) {
  std::array<std::uint8_t, 64> d{};
  d[0] = 0xAA;
  d[9] = 0xBB;
  const Frame f = Frame::from_socketcan_fd(CAN_EFF_FLAG | 0x1234, 12, CANFD_BRS | CANFD_ESI, d.data());
  EXPECT_EQ(f, Frame::make_fd(0x1234, std::span<const std::uint8_t>(d.data(), 12), true, true, true));
  // A length that is no FD length is padded with zeros up to the next one.
  const Frame g = Frame::from_socketcan_fd(0x10, 10, 0, d.data());
  EXPECT_EQ(g.dlc, 9);
  EXPECT_EQ(g.payload().size(), 12U);
  EXPECT_EQ(g.data[9], 0xBB);
  EXPECT_EQ(g.data[10], 0);
  EXPECT_THROW(Frame::from_socketcan_fd(0x10, 65, 0, d.data()), std::invalid_argument);
  EXPECT_THROW(Frame::from_socketcan_fd(CAN_RTR_FLAG | 0x10, 8, 0, d.data()), std::invalid_argument);
  EXPECT_THROW(Frame::from_socketcan_fd(CAN_ERR_FLAG | 0x10, 8, 0, d.data()), std::invalid_argument);
}

}  // namespace
}  // namespace hil::can
