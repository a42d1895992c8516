#pragma once
// Helpers of the trace reader tests: temporary files, byte builders, running a peer tool.

#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>
#include <vector>

namespace hil::can::test {

/// A fresh directory under $TMPDIR (else /dev/shm, a RAM disk, if writable, else /tmp),
/// removed with its files at the end.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    if (base == nullptr) base = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    std::string tmpl = std::string(base) + "/agv-trace-XXXXXX";
    if (::mkdtemp(tmpl.data()) == nullptr) std::abort();
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ignored;  // a destructor has no one to tell
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

inline void write_bytes(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

inline std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// Bytes in a chosen byte order.
struct Bytes {
  std::vector<std::uint8_t> v;
  bool big = false;
  Bytes& u8(std::uint8_t x) { v.push_back(x); return *this; }
  Bytes& u16(std::uint16_t x) {
    if (big) { u8(static_cast<std::uint8_t>(x >> 8)); u8(static_cast<std::uint8_t>(x)); }
    else { u8(static_cast<std::uint8_t>(x)); u8(static_cast<std::uint8_t>(x >> 8)); }
    return *this;
  }
  Bytes& u32(std::uint32_t x) {
    if (big) { u16(static_cast<std::uint16_t>(x >> 16)); u16(static_cast<std::uint16_t>(x)); }
    else { u16(static_cast<std::uint16_t>(x)); u16(static_cast<std::uint16_t>(x >> 16)); }
    return *this;
  }
  Bytes& u64(std::uint64_t x) {
    if (big) { u32(static_cast<std::uint32_t>(x >> 32)); u32(static_cast<std::uint32_t>(x)); }
    else { u32(static_cast<std::uint32_t>(x)); u32(static_cast<std::uint32_t>(x >> 32)); }
    return *this;
  }
  Bytes& raw(const std::vector<std::uint8_t>& b) { v.insert(v.end(), b.begin(), b.end()); return *this; }
  Bytes& pad4() { while (v.size() % 4) v.push_back(0); return *this; }
};

/// Runs a shell command; returns its standard output (standard error is discarded).
inline std::string run(const std::string& command, int* status = nullptr) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen((command + " 2>/dev/null").c_str(), "r"), pclose);
  std::string out;
  if (!pipe) return out;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe.get())) > 0) out.append(buf.data(), n);
  const int rc = pclose(pipe.release());
  if (status != nullptr) *status = rc;
  return out;
}

}  // namespace hil::can::test
