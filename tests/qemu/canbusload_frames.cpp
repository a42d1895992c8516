// Host side of the canbusload cross-check (test_canbusload.sh).
//   canbusload_frames write LOG    writes the frames the guest replays (candump log)
//   canbusload_frames expect LOG   prints what canbusload must count for them, per mode:
//                                  "<mode> <frames> <bits>" for exact, worst-case and
//                                  no-stuffing, from canbusload_frame_bits()
#include <cstdio>
#include <exception>
#include <random>
#include <string>

#include "can/candump.hpp"
#include "can/frame_length.hpp"

namespace {

using hil::can::Frame;

void write_log(const std::string& path) {
  hil::can::CandumpWriter w(path);
  hil::can::TimeNs t = 1'765'620'000'000'000'000;
  auto put = [&](const Frame& f) {
    t += 1'000'000;
    w.write({t, f}, "can0");
  };
  // The hand-worked frames of tests/can/test_bitstuff.cpp.
  const std::array<std::uint8_t, 8> zeros{};
  const std::array<std::uint8_t, 8> ones{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  const std::array<std::uint8_t, 8> beef{0xDE, 0xAD, 0xBE, 0xEF, 0x00, 0x11, 0x22, 0x33};
  const std::array<std::uint8_t, 8> seq{1, 2, 3, 4, 5, 6, 7, 8};
  put(Frame::make_data(0x000, {}));
  put(Frame::make_data(0x7FF, {}));
  put(Frame::make_data(0x123, zeros));
  put(Frame::make_data(0x123, ones));
  put(Frame::make_data(0x123, beef));
  put(Frame::make_data(0x18FEF100, seq, true));
  put(Frame::make_remote(0x7FF, 0));
  put(Frame::make_remote(0x123, 8));
  put(Frame::make_remote(0x1FFFFFFF, 0, true));
  put(Frame::make_remote(0x1FFFFFFF, 5, true));
  // Random frames of every kind (no error frames: a raw socket does not receive them).
  std::mt19937_64 rng(2026);
  for (int i = 0; i < 290; ++i) {
    const std::uint64_t r = rng();
    const bool ext = (r & 1U) != 0;
    const auto dlc = static_cast<std::uint8_t>((r >> 1) % 9);
    auto id = static_cast<std::uint32_t>(r >> 8) & (ext ? hil::can::kMaxExtendedId : hil::can::kMaxStandardId);
    if (((r >> 40) & 7U) == 0) id = 0;
    if (((r >> 5) & 7U) == 0) {
      put(Frame::make_remote(id, dlc, ext));
      continue;
    }
    std::array<std::uint8_t, 8> d{};
    const std::uint64_t x = rng();
    for (int b = 0; b < dlc; ++b) {
      d[b] = static_cast<std::uint8_t>(((x >> (60 - b)) & 3U) == 0 ? 0U : (x >> (8 * b)) & 0xFFU);
    }
    put(Frame::make_data(id, std::span<const std::uint8_t>(d.data(), dlc), ext));
  }
  w.commit();
}

void expect(const std::string& path) {
  using hil::can::LengthMode;
  const LengthMode modes[] = {LengthMode::exact, LengthMode::worst_case, LengthMode::no_stuffing};
  long bits[3] = {0, 0, 0};
  long frames = 0;
  hil::can::CandumpReader r(path);
  hil::can::TimedFrame f;
  while (r.next(f)) {
    for (int m = 0; m < 3; ++m) bits[m] += hil::can::canbusload_frame_bits(f.frame, modes[m]);
    ++frames;
  }
  for (int m = 0; m < 3; ++m) std::printf("%s %ld %ld\n", hil::can::to_string(modes[m]), frames, bits[m]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "write" && std::string(argv[1]) != "expect")) {
    std::fprintf(stderr, "usage: canbusload_frames write|expect LOG\n");
    return 1;
  }
  try {
    if (std::string(argv[1]) == "write") {
      write_log(argv[2]);
    } else {
      expect(argv[2]);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "canbusload_frames: %s\n", e.what());
    return 1;
  }
  return 0;
}
