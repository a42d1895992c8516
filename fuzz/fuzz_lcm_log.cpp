// libFuzzer target: the LCM logs the bench joins (a scenario's telemetry.lcmlog, staged
// or copied from a shard by merge). Malformed input must raise std::system_error with the
// byte offset, never crash or read past an event.
#include <cstddef>
#include <cstdint>
#include <system_error>

#include "bench/io/telemetry.hpp"
#include "input_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    hil::bench::lcm_log::Reader reader(fuzz_input_file(data, size));
    hil::bench::lcm_log::Event event;
    while (reader.next(event)) {
    }
  } catch (const std::system_error&) {
  }
  return 0;
}
