#include "can/pcapng.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "can/trace_error.hpp"

namespace hil::can {
namespace {

constexpr std::uint32_t kSectionHeaderBlock = 0x0A0D0D0A;
constexpr std::uint32_t kInterfaceDescriptionBlock = 0x00000001;
constexpr std::uint32_t kObsoletePacketBlock = 0x00000002;
constexpr std::uint32_t kSimplePacketBlock = 0x00000003;
constexpr std::uint32_t kEnhancedPacketBlock = 0x00000006;
constexpr std::uint32_t kByteOrderMagic = 0x1A2B3C4D;
constexpr std::uint16_t kOptEnd = 0;
constexpr std::uint16_t kShbUserAppl = 4;
constexpr std::uint16_t kIfName = 2;
constexpr std::uint16_t kIfTsresol = 9;
constexpr std::uint16_t kIfTsoffset = 14;
constexpr std::uint32_t kMaxBlockBytes = 1U << 24;  // refuse absurd lengths of corrupt files
constexpr std::uint8_t kCanfdFdf = 0x04;            // CANFD_FDF in the flags byte

std::uint32_t swap32(std::uint32_t v) { return __builtin_bswap32(v); }
std::uint16_t swap16(std::uint16_t v) { return __builtin_bswap16(v); }

std::size_t pad4(std::size_t n) { return (n + 3) & ~std::size_t{3}; }

// Appends native-order values to a small fixed block buffer.
struct BlockBuilder {
  std::array<std::uint8_t, 512> bytes{};
  std::size_t size = 0;
  void raw(const void* p, std::size_t n) {
    if (size + pad4(n) > bytes.size()) throw std::invalid_argument("pcapng block too large");
    std::memcpy(bytes.data() + size, p, n);
    size += n;
    while (size % 4 != 0) bytes[size++] = 0;
  }
  void u32(std::uint32_t v) { raw(&v, 4); }
  void u16pair(std::uint16_t a, std::uint16_t b) {
    const std::uint16_t two[2] = {a, b};
    raw(two, 4);
  }
  void option(std::uint16_t code, const void* value, std::size_t n) {
    u16pair(code, static_cast<std::uint16_t>(n));
    if (n > 0) raw(value, n);
  }
  void begin(std::uint32_t type) {
    size = 0;
    u32(type);
    u32(0);  // total length, patched by finish()
  }
  void finish() {
    const auto total = static_cast<std::uint32_t>(size + 4);
    std::memcpy(bytes.data() + 4, &total, 4);
    u32(total);
  }
};

}  // namespace

void encode_socketcan_packet(const Frame& frame, std::uint8_t out[kSocketcanPacketBytes]) {
  const std::uint32_t id = frame.socketcan_id();
  out[0] = static_cast<std::uint8_t>(id >> 24);
  out[1] = static_cast<std::uint8_t>(id >> 16);
  out[2] = static_cast<std::uint8_t>(id >> 8);
  out[3] = static_cast<std::uint8_t>(id);
  const auto payload = frame.payload();
  out[4] = static_cast<std::uint8_t>(frame.is_remote() ? classical_dlc_to_length(frame.dlc)
                                                       : payload.size());
  out[5] = out[6] = 0;
  // struct can_frame's len8_dlc: a classical DLC 9..15 beside len 8.
  out[7] = !frame.is_fd() && frame.dlc > kMaxDlc && !frame.is_remote() ? frame.dlc : 0;
  std::memset(out + 8, 0, 8);
  std::memcpy(out + 8, payload.data(), payload.size() > 8 ? 8 : payload.size());
}

Frame decode_socketcan_packet(const std::uint8_t* p, std::size_t size) {
  if (size < 8) {
    throw std::invalid_argument(fmt::format(
        "a SocketCAN packet of {} bytes: expected at least the 8-byte header", size));
  }
  const std::uint32_t can_id = static_cast<std::uint32_t>(p[0]) << 24 |
                               static_cast<std::uint32_t>(p[1]) << 16 |
                               static_cast<std::uint32_t>(p[2]) << 8 | p[3];
  const std::uint8_t len = p[4];
  // struct canfd_frame: CANFD_FDF in the flags byte (Linux 5.14 and later), a length
  // above 8, or more than the 16 bytes of a struct can_frame captured (CANFD_MTU is 72).
  if ((p[5] & kCanfdFdf) != 0 || len > 8 || size > kSocketcanPacketBytes) {
    if (len > kMaxFdData) {
      throw std::invalid_argument(fmt::format("CAN FD frame with length {}: at most 64", len));
    }
    if ((can_id & kSocketCanErrFlag) != 0 || (can_id & kSocketCanRtrFlag) != 0) {
      throw std::invalid_argument(fmt::format(
          "CAN FD frame with CAN_{}_FLAG set: CAN FD has no remote or error frames",
          (can_id & kSocketCanErrFlag) != 0 ? "ERR" : "RTR"));
    }
    if (size < 8U + len) {
      throw std::invalid_argument(fmt::format(
          "CAN FD packet with length {} has only {} data bytes captured", len, size - 8));
    }
    return Frame::from_socketcan_fd(can_id, len, p[5], p + 8);
  }
  const bool remote = (can_id & kSocketCanRtrFlag) != 0 && (can_id & kSocketCanErrFlag) == 0;
  if (!remote && size < 8U + len) {
    throw std::invalid_argument(fmt::format(
        "SocketCAN packet with length {} has only {} data bytes captured", len, size - 8));
  }
  return Frame::from_socketcan(can_id, len, p + 8, p[7]);
}

bool decode_can_packet(std::uint32_t linktype, const std::uint8_t* p, std::size_t size, Frame& out,
                       std::uint32_t& ifindex) {
  ifindex = 0;
  if (linktype == kLinktypeCanSocketcan) {
    out = decode_socketcan_packet(p, size);
    return true;
  }
  std::size_t header = 0;
  std::uint16_t protocol = 0;
  if (linktype == kLinktypeLinuxSll) {
    header = 16;
    if (size < header) throw std::invalid_argument(fmt::format("a Linux cooked (SLL) packet of {} bytes: expected at least its 16-byte header", size));
    protocol = static_cast<std::uint16_t>(p[14] << 8 | p[15]);
  } else if (linktype == kLinktypeLinuxSll2) {
    header = 20;
    if (size < header) throw std::invalid_argument(fmt::format("a Linux cooked (SLL2) packet of {} bytes: expected at least its 20-byte header", size));
    protocol = static_cast<std::uint16_t>(p[0] << 8 | p[1]);
    ifindex = static_cast<std::uint32_t>(p[4]) << 24 | static_cast<std::uint32_t>(p[5]) << 16 |
              static_cast<std::uint32_t>(p[6]) << 8 | p[7];
  } else {
    throw std::invalid_argument(fmt::format("link type {} holds no CAN frames", linktype));
  }
  constexpr std::uint16_t kEthPCan = 0x000C, kEthPCanFd = 0x000D;
  if (protocol != kEthPCan && protocol != kEthPCanFd) return false;
  const std::uint8_t* f = p + header;
  const std::size_t n = size - header;
  if (n < 8) {
    throw std::invalid_argument(fmt::format("a cooked CAN packet with {} bytes after its header: expected at least 8", n));
  }
  // The same packet as LINKTYPE_CAN_SOCKETCAN has it: can_id in network byte order.
  std::array<std::uint8_t, kSocketcanFdPacketBytes> copy{};
  const std::size_t take = std::min(n, copy.size());
  std::memcpy(copy.data(), f, take);
  copy[0] = f[3];
  copy[1] = f[2];
  copy[2] = f[1];
  copy[3] = f[0];
  if (protocol == kEthPCanFd) {
    if (n < 8U + std::min<std::size_t>(f[4], kMaxFdData) && f[4] <= kMaxFdData) {
      throw std::invalid_argument(fmt::format("CAN FD packet with length {} has only {} data bytes captured", f[4], n - 8));
    }
    copy[5] |= kCanfdFdf;
  }
  out = decode_socketcan_packet(copy.data(), take);
  return true;
}

void encode_socketcan_fd_packet(const Frame& frame, std::uint8_t out[kSocketcanFdPacketBytes]) {
  const std::uint32_t id = frame.socketcan_id();
  out[0] = static_cast<std::uint8_t>(id >> 24);
  out[1] = static_cast<std::uint8_t>(id >> 16);
  out[2] = static_cast<std::uint8_t>(id >> 8);
  out[3] = static_cast<std::uint8_t>(id);
  const auto payload = frame.payload();
  out[4] = static_cast<std::uint8_t>(payload.size());
  out[5] = frame.socketcan_fd_flags();
  out[6] = out[7] = 0;
  std::memset(out + 8, 0, kMaxFdData);
  std::memcpy(out + 8, payload.data(), payload.size());
}

// ---------------------------------------------------------------------------- writer

PcapngWriter::PcapngWriter(const std::string& path, const PcapngWriteOptions& options)
    : file_(path) {
  BlockBuilder b;
  b.begin(kSectionHeaderBlock);
  b.u32(kByteOrderMagic);
  b.u16pair(1, 0);  // version 1.0
  const std::uint64_t unknown_length = std::numeric_limits<std::uint64_t>::max();
  b.raw(&unknown_length, 8);
  // A block without options ends at its header (no lone opt_endofopt), as the bench's
  // traces have always been written.
  if (!options.application.empty()) {
    b.option(kShbUserAppl, options.application.data(), options.application.size());
    b.option(kOptEnd, nullptr, 0);
  }
  b.finish();
  file_.write(b.bytes.data(), b.size);
}

std::uint32_t PcapngWriter::interface_id(std::string_view name) {
  if (last_ < interfaces_.size() && interfaces_[last_] == name) return static_cast<std::uint32_t>(last_);
  for (std::size_t i = 0; i < interfaces_.size(); ++i) {
    if (interfaces_[i] == name) {
      last_ = i;
      return static_cast<std::uint32_t>(i);
    }
  }
  if (name.empty() || name.size() > 255) {
    throw std::invalid_argument("pcapng interface name must have 1 to 255 characters");
  }
  BlockBuilder b;
  b.begin(kInterfaceDescriptionBlock);
  b.u16pair(kLinktypeCanSocketcan, 0);
  b.u32(0);  // snaplen: no limit
  b.option(kIfName, name.data(), name.size());
  const std::uint8_t nanoseconds = 9;  // if_tsresol: 10^-9 s
  b.option(kIfTsresol, &nanoseconds, 1);
  b.option(kOptEnd, nullptr, 0);
  b.finish();
  file_.write(b.bytes.data(), b.size);
  interfaces_.emplace_back(name);
  last_ = interfaces_.size() - 1;
  return static_cast<std::uint32_t>(last_);
}

void PcapngWriter::write(const TimedFrame& frame, std::string_view interface_name) {
  if (frame.time_ns < 0) {
    throw std::invalid_argument(fmt::format("pcapng cannot hold the negative time {} ns", frame.time_ns));
  }
  const std::uint32_t id = interface_id(interface_name);
  const auto ticks = static_cast<std::uint64_t>(frame.time_ns);
  if (frame.frame.is_fd()) {  // a 72-byte struct canfd_frame
    std::uint32_t fd_block[26];
    fd_block[0] = kEnhancedPacketBlock;
    fd_block[1] = sizeof fd_block;
    fd_block[2] = id;
    fd_block[3] = static_cast<std::uint32_t>(ticks >> 32);
    fd_block[4] = static_cast<std::uint32_t>(ticks);
    fd_block[5] = kSocketcanFdPacketBytes;
    fd_block[6] = kSocketcanFdPacketBytes;
    std::uint8_t packet[kSocketcanFdPacketBytes];
    encode_socketcan_fd_packet(frame.frame, packet);
    std::memcpy(&fd_block[7], packet, sizeof packet);
    fd_block[25] = sizeof fd_block;
    file_.write(fd_block, sizeof fd_block);
    ++frames_;
    return;
  }
  std::uint32_t block[12];
  block[0] = kEnhancedPacketBlock;
  block[1] = sizeof block;
  block[2] = id;
  block[3] = static_cast<std::uint32_t>(ticks >> 32);
  block[4] = static_cast<std::uint32_t>(ticks);
  block[5] = kSocketcanPacketBytes;  // captured
  block[6] = kSocketcanPacketBytes;  // on the wire
  std::uint8_t packet[kSocketcanPacketBytes];
  encode_socketcan_packet(frame.frame, packet);
  std::memcpy(&block[7], packet, sizeof packet);
  block[11] = sizeof block;
  file_.write(block, sizeof block);
  ++frames_;
}

void PcapngWriter::commit(FileSyncer* syncer) { file_.commit(syncer); }

// ---------------------------------------------------------------------------- reader

PcapngReader::PcapngReader(const std::string& path) : PcapngReader(InputFile(path)) {}

PcapngReader::PcapngReader(InputFile file) : file_(std::move(file)) {
  body_.reserve(256);
  // A Section Header Block's type, length and byte-order magic first, or not pcapng at all.
  const std::string_view start = file_.peek(12);
  std::uint32_t type = 0;
  if (start.size() >= 12) std::memcpy(&type, start.data(), 4);
  if (type != kSectionHeaderBlock) {
    fail(0, "not a pcapng file: expected a Section Header Block (0x0A0D0D0A) at the start");
  }
  BlockHeader head;
  read_block_header(head);
  read_section_header(head.offset, head.total);
}

void PcapngReader::fail(std::uint64_t offset, const std::string& message) const {
  throw TraceParseError(file_.path(), 0, 0, fmt::format("byte offset {}: {}", offset, message));
}

// Reads `n` bytes into body_, growing it only as the data arrives, so that a corrupt
// length cannot make us allocate (and zero) megabytes the file does not hold.
bool PcapngReader::read_body(std::size_t n) {
  body_.clear();
  while (body_.size() < n) {
    const std::size_t old = body_.size();
    const std::size_t chunk = std::min<std::size_t>(n - old, 1U << 16);
    body_.resize(old + chunk);
    if (file_.read(body_.data() + old, chunk) != chunk) return false;
  }
  return true;
}

std::uint32_t PcapngReader::u32(std::size_t at) const {
  std::uint32_t v;
  std::memcpy(&v, body_.data() + at, 4);
  return swap_ ? swap32(v) : v;
}

std::uint16_t PcapngReader::u16(std::size_t at) const {
  std::uint16_t v;
  std::memcpy(&v, body_.data() + at, 2);
  return swap_ ? swap16(v) : v;
}

// The next block's type and leading length, in its section's byte order, or false at the
// end of the file. A Section Header Block's type reads the same in either order; its
// byte-order magic, read here too, sets the order of the section (swap_).
bool PcapngReader::read_block_header(BlockHeader& out) {
  out.offset = file_.offset();
  std::uint32_t head[2];
  const std::size_t got = file_.read(head, sizeof head);
  if (got == 0) return false;
  if (got < sizeof head) fail(out.offset, "truncated block header: expected type and length");
  if (head[0] == kSectionHeaderBlock) {
    std::uint32_t magic;
    if (file_.read(&magic, 4) != 4) fail(out.offset, "truncated Section Header Block");
    if (magic == kByteOrderMagic) {
      swap_ = false;
    } else if (magic == swap32(kByteOrderMagic)) {
      swap_ = true;
    } else {
      fail(out.offset + 8, fmt::format("expected the byte-order magic 0x1A2B3C4D, found 0x{:08X}", magic));
    }
  }
  out.type = swap_ ? swap32(head[0]) : head[0];
  out.total = swap_ ? swap32(head[1]) : head[1];
  return true;
}

// The SHB after its first 12 bytes (type, length, magic) have been read.
void PcapngReader::read_section_header(std::uint64_t block_offset, std::uint32_t total) {
  if (total < 28 || total % 4 != 0 || total > kMaxBlockBytes) {
    fail(block_offset, fmt::format("Section Header Block length {}: expected a multiple of 4, at least 28", total));
  }
  if (!read_body(total - 12)) fail(block_offset, "truncated Section Header Block");
  const std::uint16_t major = u16(0);
  if (major != 1) fail(block_offset + 12, fmt::format("pcapng version {}: expected 1", major));
  if (u32(body_.size() - 4) != total) {
    fail(block_offset + total - 4, "Section Header Block: trailing length differs from the leading one");
  }
  interfaces_.clear();  // interface ids are per section
}

void PcapngReader::read_interface(std::uint64_t block_offset) {
  if (body_.size() < 8 + 4) fail(block_offset, "Interface Description Block too short");
  Interface iface;
  iface.linktype = u16(0);
  std::size_t at = 8;
  const std::size_t end = body_.size() - 4;  // before the trailing length
  while (at + 4 <= end) {
    const std::uint16_t code = u16(at);
    const std::uint16_t length = u16(at + 2);
    at += 4;
    if (code == kOptEnd) break;
    if (at + length > end) fail(block_offset + 8 + at, "interface option runs past its block");
    const auto* value = body_.data() + at;
    if (code == kIfName) {
      iface.name.assign(reinterpret_cast<const char*>(value), length);
      while (!iface.name.empty() && iface.name.back() == '\0') iface.name.pop_back();
    } else if (code == kIfTsresol && length >= 1) {
      iface.resolution_power_of_two = (value[0] & 0x80) != 0;
      iface.resolution_exponent = value[0] & 0x7F;
      if (iface.resolution_power_of_two ? iface.resolution_exponent > 34
                                        : iface.resolution_exponent > 19) {
        fail(block_offset + 8 + at, fmt::format("if_tsresol 0x{:02X} is not supported", value[0]));
      }
    } else if (code == kIfTsoffset && length >= 8) {
      std::uint64_t v;
      std::memcpy(&v, value, 8);
      if (swap_) v = __builtin_bswap64(v);
      iface.offset_s = static_cast<std::int64_t>(v);
    }
    at += pad4(length);
  }
  interfaces_.push_back(std::move(iface));
}

std::int64_t PcapngReader::to_ns(const Interface& iface, std::uint64_t ticks,
                                 std::uint64_t block_offset) const {
  std::uint64_t ns = 0;
  const int e = iface.resolution_exponent;
  bool overflow = false;
  if (iface.resolution_power_of_two) {
    const std::uint64_t whole = ticks >> e;
    const std::uint64_t frac = ticks & ((std::uint64_t{1} << e) - 1);
    overflow = __builtin_mul_overflow(whole, std::uint64_t{1'000'000'000}, &ns);
    ns += (frac * 1'000'000'000ULL) >> e;
  } else if (e <= 9) {
    std::uint64_t scale = 1;
    for (int i = e; i < 9; ++i) scale *= 10;
    overflow = __builtin_mul_overflow(ticks, scale, &ns);
  } else {
    std::uint64_t scale = 1;
    for (int i = 9; i < e; ++i) scale *= 10;
    ns = ticks / scale;
  }
  std::int64_t out = 0;
  if (overflow || ns > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()) ||
      __builtin_mul_overflow(iface.offset_s, std::int64_t{1'000'000'000}, &out) ||
      __builtin_add_overflow(out, static_cast<std::int64_t>(ns), &out)) {
    fail(block_offset, "timestamp does not fit signed 64-bit nanoseconds");
  }
  return out;
}

bool PcapngReader::next(TimedFrame& out) {
  for (;;) {
    BlockHeader head;
    if (!read_block_header(head)) return false;
    const std::uint64_t block_offset = head.offset;
    const std::uint32_t type = head.type;
    const std::uint32_t total = head.total;
    if (type == kSectionHeaderBlock) {
      read_section_header(block_offset, total);
      continue;
    }
    if (total < 12 || total % 4 != 0 || total > kMaxBlockBytes) {
      fail(block_offset, fmt::format("block length {}: expected a multiple of 4 from 12 to {}", total, kMaxBlockBytes));
    }
    if (!read_body(total - 8)) {
      fail(block_offset, fmt::format("truncated block of type 0x{:08X}: {} bytes announced", type, total));
    }
    if (u32(body_.size() - 4) != total) {
      fail(block_offset + total - 4, "trailing block length differs from the leading one");
    }
    switch (type) {
      case kInterfaceDescriptionBlock:
        read_interface(block_offset);
        continue;
      case kObsoletePacketBlock:
      case kSimplePacketBlock:
        ++skipped_packets_;
        continue;
      case kEnhancedPacketBlock:
        break;
      default:
        ++skipped_blocks_;
        continue;
    }
    if (body_.size() < 20 + 4) fail(block_offset, "Enhanced Packet Block too short");
    const std::uint32_t iface_id = u32(0);
    if (iface_id >= interfaces_.size()) {
      fail(block_offset + 8, fmt::format("packet of interface {}, but {} interface(s) described",
                                         iface_id, interfaces_.size()));
    }
    const Interface& iface = interfaces_[iface_id];
    if (!is_can_linktype(iface.linktype)) {
      ++skipped_packets_;
      continue;
    }
    const std::uint32_t captured = u32(12);
    if (20 + std::size_t{captured} > body_.size() - 4) {
      fail(block_offset + 20, fmt::format("captured length {} runs past its block", captured));
    }
    const std::uint64_t ticks = static_cast<std::uint64_t>(u32(4)) << 32 | u32(8);
    std::uint32_t ifindex = 0;
    try {
      if (!decode_can_packet(iface.linktype, body_.data() + 20, captured, out.frame, ifindex)) {
        ++skipped_packets_;  // a cooked packet of another protocol
        continue;
      }
    } catch (const std::invalid_argument& e) {
      fail(block_offset + 28, e.what());
    }
    out.time_ns = to_ns(iface, ticks, block_offset);
    last_interface_ = iface_id;
    if (iface.linktype == kLinktypeLinuxSll2 && (iface.name.empty() || iface.name == "any")) {
      cooked_name_ = std::to_string(ifindex);
      cooked_ = true;
    } else {
      cooked_ = false;
    }
    ++frames_;
    return true;
  }
}

const std::string& PcapngReader::interface_name() const {
  static const std::string kNone;
  if (cooked_) return cooked_name_;
  return last_interface_ < interfaces_.size() ? interfaces_[last_interface_].name : kNone;
}

}  // namespace hil::can
