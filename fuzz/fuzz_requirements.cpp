// libFuzzer target: the analyzer's requirement files (YAML written by hand). Each input is
// read twice: without a DBC, and with fixtures/agv.dbc, so that the resolution of message,
// node and signal names (ids by name, rta nodes and messages, plot_signals, "did you mean")
// is fuzzed too. Anything malformed must be a RequirementsError, never a crash or another
// exception.
#include <cstddef>
#include <cstdint>
#include <string>

#include "analyzer/requirements.hpp"
#include "can/dbc.hpp"

namespace {

const hil::can::Database& catalogue() {
  static const hil::can::Database db = hil::can::load_dbc(AGV_FUZZ_DBC);
  return db;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const hil::can::Database* db : {static_cast<const hil::can::Database*>(nullptr), &catalogue()}) {
    try {
      (void)hil::analyzer::parse_requirements(text, "fuzz.yaml", db);
    } catch (const hil::analyzer::RequirementsError&) {
    }
  }
  return 0;
}
