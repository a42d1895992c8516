// libFuzzer target: candump logs from the field and the cansend frame syntax. Malformed
// input must raise TraceParseError with a location, never crash; every frame that parses
// must format and parse back to itself; a file mapped and read(2) gives the same.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "can/candump.hpp"
#include "can/cansend.hpp"
#include "can/trace_error.hpp"
#include "input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace hil::can;
  // The frame syntax on its own.
  try {
    const Frame f = parse_cansend(std::string_view(reinterpret_cast<const char*>(data), size));
    if (!(parse_cansend(format_cansend(f)) == f)) std::abort();
  } catch (const TraceParseError&) {
  }
  // The whole input as a log file, through a small buffer so lines straddle refills,
  // mapped and read(2): both must give the same frames and the same error.
  const std::string& path = fuzz_input_file(data, size);
  for (bool skip_fd : {false, true}) {
    std::string outcome[2];
    for (bool map_file : {true, false}) {
      std::string& seen = outcome[map_file ? 0 : 1];
      try {
        CandumpReader reader(path, CandumpReadOptions{.skip_fd = skip_fd, .buffer_bytes = 4096, .map_file = map_file});
        TimedFrame frame;
        CandumpWriteOptions nine;
        nine.decimals = 9;
        while (reader.next(frame)) {
          seen += format_candump_line(frame, reader.interface_name(), reader.direction(), nine);
          seen += std::to_string(reader.line_number());
          if (!(parse_cansend(format_cansend(frame.frame)) == frame.frame)) std::abort();
        }
        seen += "end " + std::to_string(reader.skipped_lines()) + " " + std::to_string(reader.skipped_fd_lines());
      } catch (const TraceParseError& e) {
        seen += e.what();
      }
    }
    if (outcome[0] != outcome[1]) std::abort();
  }
  return 0;
}
