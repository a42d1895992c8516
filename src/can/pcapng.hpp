#pragma once
// pcapng files (draft-ietf-opsawg-pcapng) holding CAN frames with the link type
// LINKTYPE_CAN_SOCKETCAN (227): what Wireshark, tshark and libpcap write for a SocketCAN
// interface, and what they read back. The reader also takes Linux cooked captures
// (LINKTYPE_LINUX_SLL 113, LINKTYPE_LINUX_SLL2 276) of CAN and CAN FD, see below.
//
// Each packet is the 16-byte SocketCAN header and data (docs/trace-formats.md):
//   bytes 0-3  can_id, network byte order, with CAN_EFF_FLAG / CAN_RTR_FLAG / CAN_ERR_FLAG
//   byte  4    payload length (DLC 0..8)
//   bytes 5-7  padding / reserved, 0
//   bytes 8-15 data, zero beyond the length
//
// The writer puts one Section Header Block, one Interface Description Block per interface
// (if_name, if_tsresol = 9: timestamps in nanoseconds) written when the interface first
// appears, and one Enhanced Packet Block per frame. The reader takes any byte order,
// several sections, any if_tsresol (powers of 10 or 2) and if_tsoffset; packets of other
// link types, cooked packets of other protocols, Simple/obsolete Packet Blocks and unknown
// blocks are skipped and counted. A cooked SLL2 packet of an interface named "any" (or
// unnamed) takes its interface index as its interface name ("3"), so that each CAN
// interface of a "-i any" capture is its own bus.
//
// Written by hand: libpcap (the Debian library for these files) writes only classic pcap,
// and its readers report a damaged file without the byte offset; the block format is
// small and fully specified.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "can/file_io.hpp"
#include "can/frame.hpp"

namespace hil::can {

inline constexpr std::uint16_t kLinktypeCanSocketcan = 227;
inline constexpr std::size_t kSocketcanPacketBytes = 16;

/// Writes the 16-byte LINKTYPE_CAN_SOCKETCAN packet of `frame` into `out`.
void encode_socketcan_packet(const Frame& frame, std::uint8_t out[kSocketcanPacketBytes]);
/// The 72-byte packet of a CAN FD frame (struct canfd_frame: id, len, flags with
/// CANFD_FDF, CANFD_BRS, CANFD_ESI, 64 data bytes).
inline constexpr std::size_t kSocketcanFdPacketBytes = 72;
void encode_socketcan_fd_packet(const Frame& frame, std::uint8_t out[kSocketcanFdPacketBytes]);
/// Decodes a LINKTYPE_CAN_SOCKETCAN packet of `size` captured bytes: struct can_frame
/// (with len8_dlc), or struct canfd_frame when CANFD_FDF is set, len is above 8 or more
/// than 16 bytes were captured. Throws std::invalid_argument (saying what is wrong) for a
/// short or malformed packet.
Frame decode_socketcan_packet(const std::uint8_t* packet, std::size_t size);

// Linux cooked captures ("tcpdump -i any", "tshark -i any", captures of several
// interfaces): LINKTYPE_LINUX_SLL (113, a 16-byte header with the protocol at bytes
// 14-15) and LINKTYPE_LINUX_SLL2 (276, a 20-byte header with the protocol at bytes 0-1
// and the interface index at bytes 4-7), all big-endian. Protocol ETH_P_CAN (0x000C) is
// a struct can_frame, ETH_P_CANFD (0x000D) a struct canfd_frame, with can_id in the
// capturing host's byte order (little-endian: x86 and ARM hosts, as tshark reads them),
// not in network order as in LINKTYPE_CAN_SOCKETCAN.
inline constexpr std::uint16_t kLinktypeLinuxSll = 113;
inline constexpr std::uint16_t kLinktypeLinuxSll2 = 276;

/// True for the link types whose packets may hold CAN frames (227, 113, 276).
constexpr bool is_can_linktype(std::uint32_t linktype) {
  return linktype == kLinktypeCanSocketcan || linktype == kLinktypeLinuxSll || linktype == kLinktypeLinuxSll2;
}

/// Decodes a packet of link type 227, 113 or 276 into `out`. False (and `out` untouched)
/// for a cooked packet of another protocol (IP, ARP, CAN XL ...), which readers skip and
/// count. `ifindex` receives SLL2's interface index (0 otherwise). Throws
/// std::invalid_argument for a short or malformed packet.
bool decode_can_packet(std::uint32_t linktype, const std::uint8_t* packet, std::size_t size, Frame& out,
                       std::uint32_t& ifindex);

struct PcapngWriteOptions {
  /// shb_userappl of the Section Header Block; "" writes a Section Header Block without
  /// options (the bench's traces).
  std::string application = "agv-hil";
};

/// Streams frames into a pcapng file. Nothing appears under `path` until commit().
class PcapngWriter {
 public:
  explicit PcapngWriter(const std::string& path, const PcapngWriteOptions& options = {});
  PcapngWriter(PcapngWriter&&) noexcept = default;
  PcapngWriter& operator=(PcapngWriter&&) noexcept = default;

  /// Appends one frame seen on `interface_name` (e.g. "can0"). Throws
  /// std::invalid_argument for a negative time or an empty interface name.
  void write(const TimedFrame& frame, std::string_view interface_name);
  /// Writes the Interface Description Block of `interface_name` now (otherwise it is
  /// written with the interface's first frame), so a file without frames still names it.
  void declare_interface(std::string_view interface_name) { interface_id(interface_name); }
  /// Finishes the file and renames it into place (`syncer`: OutputFile::commit).
  void commit(FileSyncer* syncer = nullptr);
  std::uint64_t frames_written() const { return frames_; }

 private:
  std::uint32_t interface_id(std::string_view name);
  OutputFile file_;
  std::vector<std::string> interfaces_;
  std::size_t last_ = 0;  // the interface of the last frame, compared first: frames come in runs
  std::uint64_t frames_ = 0;
};

/// Streams the CAN frames of a pcapng file. Move-only.
class PcapngReader {
 public:
  /// Opens `path` and reads its first Section Header Block. Throws std::system_error if
  /// it cannot be opened, TraceParseError if it is not pcapng.
  explicit PcapngReader(const std::string& path);
  /// Reads an input already open (its unread bytes first), e.g. after sniffing its format.
  explicit PcapngReader(InputFile file);

  /// The next CAN frame, or false at the end. Throws TraceParseError (file, byte offset of
  /// the block and what was expected) on a malformed block or CAN packet.
  bool next(TimedFrame& out);

  /// if_name of the interface of the last frame ("" if the file gives none).
  const std::string& interface_name() const;
  std::uint32_t interface_id() const { return last_interface_; }
  const std::string& path() const { return file_.path(); }
  std::uint64_t frames_read() const { return frames_; }
  /// Packets skipped: other link types and protocols, Simple and obsolete Packet Blocks.
  std::uint64_t skipped_packets() const { return skipped_packets_; }
  /// Blocks of other kinds (statistics, name resolution, custom, ...) skipped.
  std::uint64_t skipped_blocks() const { return skipped_blocks_; }

 private:
  struct Interface {
    std::uint16_t linktype = 0;
    std::string name;
    bool resolution_power_of_two = false;
    std::uint8_t resolution_exponent = 6;  // default: microseconds
    std::int64_t offset_s = 0;
  };
  [[noreturn]] void fail(std::uint64_t offset, const std::string& message) const;
  struct BlockHeader {
    std::uint64_t offset = 0;  // of the block's first byte
    std::uint32_t type = 0;
    std::uint32_t total = 0;  // the leading block length
  };
  bool read_block_header(BlockHeader& out);
  void read_section_header(std::uint64_t block_offset, std::uint32_t total_length);
  void read_interface(std::uint64_t block_offset);
  bool read_body(std::size_t n);
  std::uint32_t u32(std::size_t at) const;
  std::uint16_t u16(std::size_t at) const;
  std::int64_t to_ns(const Interface& iface, std::uint64_t ticks, std::uint64_t block_offset) const;

  InputFile file_;
  std::vector<std::uint8_t> body_;  // the current block's body, reused
  bool swap_ = false;               // section is in the other byte order
  std::vector<Interface> interfaces_;
  std::uint32_t last_interface_ = 0;
  std::uint64_t frames_ = 0;
  std::uint64_t skipped_packets_ = 0;
  std::uint64_t skipped_blocks_ = 0;
  bool cooked_ = false;       // the last frame came from an SLL2 packet of "any"
  std::string cooked_name_;  // its interface index
};

}  // namespace hil::can
