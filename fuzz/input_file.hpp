#pragma once
// For fuzz targets whose parser reads a file by path: the input is written to one
// temporary file per process (in /dev/shm when it exists), rewritten for each input and
// removed when the process exits.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace fuzz_detail {
struct RemovedAtExit {
  std::string path;
  ~RemovedAtExit() { ::unlink(path.c_str()); }  // at exit nobody is left to tell of a failure
};
}  // namespace fuzz_detail

inline const std::string& fuzz_input_file(const std::uint8_t* data, std::size_t size) {
  static const fuzz_detail::RemovedAtExit file{[] {
    const char* dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    return std::string(dir) + "/agv-fuzz-" + std::to_string(::getpid());
  }()};
  std::FILE* f = std::fopen(file.path.c_str(), "wb");
  // An empty input has no data pointer to give fwrite.
  if (f == nullptr || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) std::abort();
  return file.path;
}
