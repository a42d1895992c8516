// Every malformed file under tests/bad_inputs/FORMAT/ must be rejected by its parser with
// the located error written beside it in NAME.expected (the first line of the message,
// "FILE:LINE:COL: error: expected ..."), and with the parser's own error type: no crash,
// no other exception, no silent acceptance. Paths are relative to the source tree, so
// the expected messages are the ones a user sees when running from the repository root.
#include <unistd.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>

#include "analyzer/requirements.hpp"
#include "bench/campaign/campaign.hpp"
#include "bench/io/socketcand_protocol.hpp"
#include "can/candump.hpp"
#include "can/candump_screen.hpp"
#include "can/dbc.hpp"
#include "can/asc.hpp"
#include "can/blf.hpp"
#include "can/pcap.hpp"
#include "can/pcapng.hpp"
#include "can/trace_error.hpp"
#include "can/trc.hpp"
#include "plant/world_file.hpp"

namespace {

namespace fs = std::filesystem;
using Parser = std::function<std::optional<std::string>(const std::string& path)>;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string first_line(const std::string& text) { return text.substr(0, text.find('\n')); }

// A trace reader read to its end: the error, or nullopt when the whole file was read.
template <typename Reader>
std::optional<std::string> read_all(const std::string& path) {
  try {
    Reader reader(path);
    hil::can::TimedFrame frame;
    while (reader.next(frame)) {
    }
  } catch (const hil::can::TraceParseError& e) {
    return e.what();
  }
  return std::nullopt;
}

// Each returns the error message, or nullopt when the file was accepted. Any exception
// other than the parser's own error type escapes and fails the test.
const std::map<std::string, Parser>& parsers() {
  static const std::map<std::string, Parser> table = {
      {"candump", read_all<hil::can::CandumpReader>},
      {"asc", read_all<hil::can::AscReader>},
      {"pcap", read_all<hil::can::PcapReader>},
      {"blf", read_all<hil::can::BlfReader>},
      {"trc", read_all<hil::can::TrcReader>},
      {"candump_screen", read_all<hil::can::CandumpScreenReader>},
      {"pcapng", read_all<hil::can::PcapngReader>},
      {"world",
       [](const std::string& path) -> std::optional<std::string> {
         try {
           hil::plant::load_world(path);
         } catch (const hil::plant::WorldFileError& e) {
           return e.what();
         }
         return std::nullopt;
       }},
      {"dbc",
       [](const std::string& path) -> std::optional<std::string> {
         try {
           hil::can::load_dbc(path);
         } catch (const hil::can::DbcError& e) {
           return e.what();
         }
         return std::nullopt;
       }},
      {"requirements",
       [](const std::string& path) -> std::optional<std::string> {
         try {
           hil::analyzer::load_requirements(path);
         } catch (const hil::analyzer::RequirementsError& e) {
           return e.what();
         }
         return std::nullopt;
       }},
      {"campaign",
       [](const std::string& path) -> std::optional<std::string> {
         try {
           const hil::bench::Campaign c = hil::bench::load_campaign(path);
           // What the runner checks before a run: the signals to plot are in the catalogue.
           const auto errors = hil::bench::check_plot_signals(c, hil::can::load_dbc(AGV_SOURCE_DIR "/fixtures/agv.dbc"));
           if (!errors.empty()) return errors.front();
         } catch (const hil::bench::CampaignError& e) {
           return e.errors().empty() ? std::string(e.what()) : e.errors().front();
         }
         return std::nullopt;
       }},
      {"socketcand",
       [](const std::string& path) -> std::optional<std::string> {
         // The reply the bridge sends to the first malformed element.
         std::string buffer = slurp(path);
         std::optional<std::string> error;
         hil::bench::socketcand::take_elements(buffer, [&](std::string_view element) {
           auto parsed = hil::bench::socketcand::parse_element(element);
           if (!error && !parsed.command) error = hil::bench::socketcand::format_error(parsed.error);
           if (!error && parsed.command->kind == hil::bench::socketcand::Command::Kind::unknown) {
             error = hil::bench::socketcand::format_error("unknown command " + parsed.command->argument);
           }
           if (!error && parsed.command->kind == hil::bench::socketcand::Command::Kind::open &&
               parsed.command->argument != "can0") {
             error = hil::bench::socketcand::format_error("no such channel " + parsed.command->argument);
           }
         });
         return error;
       }},
  };
  return table;
}

TEST(BadInputs, EveryFileGivesItsExpectedError) {
  ASSERT_EQ(::chdir(AGV_SOURCE_DIR), 0);
  const fs::path root = "tests/bad_inputs";
  const bool print = std::getenv("AGV_BAD_INPUTS_PRINT") != nullptr;
  int files = 0;
  for (const auto& [format, parse] : parsers()) {
    ASSERT_TRUE(fs::is_directory(root / format)) << format;
    for (const auto& entry : fs::directory_iterator(root / format)) {
      const fs::path path = entry.path();
      if (path.extension() == ".expected") continue;
      ++files;
      const std::string relative = path.generic_string();
      const auto error = parse(relative);
      if (!error.has_value()) {
        ADD_FAILURE() << relative << " was accepted";
        continue;
      }
      const fs::path expected_path = path.string() + ".expected";
      if (print) {  // for writing a new .expected: review the message, then freeze it
        std::printf("%s\n    %s\n", relative.c_str(), first_line(*error).c_str());
        continue;
      }
      ASSERT_TRUE(fs::exists(expected_path)) << "no " << expected_path << "; got: " << *error;
      EXPECT_EQ(first_line(*error), first_line(slurp(expected_path))) << relative;
    }
  }
  EXPECT_GE(files, 60) << "the corpus is meant to hold at least 60 malformed files";
}

}  // namespace
