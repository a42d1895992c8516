// Reports: report.json parsed back, the RTA bound beside the measurement, JUnit counts and
// escaping, atomic writing. (Schema validation of both files runs in cli_test.sh.)

#include "analyzer/report.hpp"
#include "can/error_frame.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>

#include <fmt/format.h>

namespace hil::analyzer {
namespace {

constexpr TimeNs kUs = 1'000;
constexpr TimeNs kMs = 1'000'000;

namespace fs = std::filesystem;

fs::path temp_dir(const std::string& tag) {
  std::mt19937_64 rng(0x5EED + static_cast<unsigned>(::getpid()));
  const fs::path p = fs::temp_directory_path() / fmt::format("analyzer-{}-{}-{:x}", tag, ::getpid(), rng());
  fs::create_directories(p);
  return p;
}

// Two identifiers: 0x10 with queue times (exact), response 1.2 ms at most; 0x20 without.
Metrics sample_metrics() {
  MetricsEngine engine;
  const can::Frame f = can::Frame::make_data(0x10, std::vector<std::uint8_t>{1});
  Record a;
  a.frame.frame = f;
  a.frame.time_ns = 1 * kMs;
  a.queued_ns = 0;
  a.sof_ns = 100 * kUs;
  Record b = a;
  b.frame.time_ns = 11'200 * kUs;
  b.queued_ns = 10 * kMs;
  b.sof_ns = 10'300 * kUs;
  engine.add(a);
  engine.add(b);
  Record c;
  c.frame.frame = can::Frame::make_data(0x20, std::vector<std::uint8_t>{});
  c.frame.time_ns = 20 * kMs;
  engine.add(c);
  return engine.finish();
}

RtaMessage msg(std::uint32_t id, int bytes, TimeNs period) {
  RtaMessage m;
  m.id = id;
  m.name = fmt::format("M{:X}", id);
  m.data_bytes = bytes;
  m.period_ns = static_cast<double>(period);
  return m;
}

TEST(Report, JsonHasTheDocumentedFieldsAndNullsWithoutDbc) {
  const Metrics m = sample_metrics();
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  const nlohmann::json j = nlohmann::json::parse(report_json(ctx).dump());
  EXPECT_EQ(j["schema"], kReportSchema);
  EXPECT_EQ(j["bus"]["frames"], 3);
  EXPECT_EQ(j["bus"]["error_frames"], 0);
  EXPECT_EQ(j["bus"]["bits_exact"], m.bus.bits_exact);
  EXPECT_DOUBLE_EQ(j["bus"]["load_mean"].get<double>(), m.bus.load_mean);
  ASSERT_EQ(j["ids"].size(), 2U);
  const auto& id10 = j["ids"][0];
  EXPECT_EQ(id10["id"], 0x10);
  EXPECT_EQ(id10["count"], 2);
  EXPECT_EQ(id10["period_min_ns"], 10'200 * kUs);  // ends at 1 ms and 11.2 ms
  EXPECT_EQ(id10["period_max_ns"], 10'200 * kUs);
  EXPECT_EQ(id10["jitter_std_ns"], 0.0);
  EXPECT_EQ(id10["latency_max_ns"], 300 * kUs);
  EXPECT_EQ(id10["latency_method"], "exact");
  EXPECT_TRUE(id10["rta_bound_ns"].is_null());
  EXPECT_TRUE(id10["exceeds_rta_bound"].is_null());
  const auto& id20 = j["ids"][1];
  EXPECT_TRUE(id20["period_mean_ns"].is_null());  // one frame: no period
  EXPECT_EQ(id20["latency_method"], "estimated");
  EXPECT_TRUE(j["rta"].is_null());
  EXPECT_EQ(j["verdict"], "pass");  // no checks
}

// The RTA bound beside the measurement. {0x10: 1 byte, 0x20: 0 bytes} at 125 kbit/s:
//   C_10 = 65 bits = 520 us, C_20 = 55 bits = 440 us. 0x10: B = 440, R = 440 + 520 = 960 us.
//   The measured response of 0x10 is 1200 us > 960 us: flagged.
TEST(Report, MeasurementAboveItsBoundIsFlagged) {
  const Metrics m = sample_metrics();
  const RtaReport rta = analyse({msg(0x10, 1, 10 * kMs), msg(0x20, 0, 20 * kMs)});
  ASSERT_EQ(rta.results[0].response_ns, 960 * kUs);
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  ctx.rta = &rta;
  const nlohmann::json j = report_json(ctx);
  EXPECT_EQ(j["ids"][0]["rta_bound_ns"], 960 * kUs);
  EXPECT_EQ(j["ids"][0]["response_max_ns"], 1'200 * kUs);
  EXPECT_EQ(j["ids"][0]["exceeds_rta_bound"], true);
  EXPECT_EQ(j["rta"]["messages"].size(), 2U);
  EXPECT_NE(summary_text(ctx).find("OVER RTA"), std::string::npos);
  const std::string html = report_html(ctx);
  EXPECT_NE(html.find("<tr id=\"id-0x010\" class=\"failing\" data-detail=\"hist-0x010\" title=\"response above the RTA bound\">"),
            std::string::npos);
  const std::string text = rta_text(rta, {});
  EXPECT_NE(text.find("0x010"), std::string::npos);
  EXPECT_NE(text.find("960.0"), std::string::npos);
}

TEST(Report, JunitOneTestcasePerCheckWithEscaping) {
  const Metrics m = sample_metrics();
  ReportContext ctx;
  ctx.inputs = {"a&b.log"};
  ctx.metrics = &m;
  Check pass;
  pass.name = "bus.load_mean";
  pass.group = "bus";
  pass.passed = true;
  Check fail;
  fail.name = "id.0x010.latency_max";
  fail.group = "id.0x010";
  fail.passed = false;
  fail.detail = "latency max 300 us > limit 100 us <&>";
  ctx.checks = {pass, fail};
  const std::string x = junit_xml(ctx);
  EXPECT_NE(x.find("tests=\"2\" failures=\"1\""), std::string::npos);
  std::size_t cases = 0;
  for (std::size_t at = x.find("<testcase "); at != std::string::npos; at = x.find("<testcase ", at + 1)) ++cases;
  EXPECT_EQ(cases, 2U);
  EXPECT_NE(x.find("value=\"a&amp;b.log\""), std::string::npos);
  EXPECT_NE(x.find("limit 100 us &lt;&amp;&gt;"), std::string::npos);
  EXPECT_EQ(x.find("<&>"), std::string::npos);
  // The pages' escape: the apostrophe as &#39;, control characters (not XML) as '?'.
  ctx.inputs = {"it's\x02.log"};
  const std::string y = junit_xml(ctx);
  EXPECT_NE(y.find("value=\"it&#39;s?.log\""), std::string::npos) << y;
  EXPECT_EQ(y.find("&apos;"), std::string::npos);
  EXPECT_FALSE(ctx.passed());
  EXPECT_EQ(report_json(ctx)["verdict"], "fail");
}

TEST(Report, WritesAllThreeOrNothing) {
  const Metrics m = sample_metrics();
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  const fs::path dir = temp_dir("ok") / "nested";
  write_reports(ctx, dir);
  for (const char* name : {"report.json", "junit.xml", "report.html"}) EXPECT_TRUE(fs::exists(dir / name)) << name;
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 3U);  // no temporary left behind
  const std::string html = [&] {
    std::ifstream in(dir / "report.html");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  EXPECT_NE(html.find("<svg"), std::string::npos);
  // Self-contained: scripts are inline, nothing is loaded by URL.
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("href=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<link rel=\"stylesheet\""), std::string::npos);
  fs::remove_all(dir.parent_path());

  // The output "folder" is a file: an error, and nothing written.
  const fs::path base = temp_dir("bad");
  { std::ofstream(base / "out") << "x"; }
  EXPECT_THROW(write_reports(ctx, base / "out"), std::system_error);
  std::size_t left = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(base)) ++left;
  EXPECT_EQ(left, 1U);
  fs::remove_all(base);
}

TEST(Report, CanFdFiguresInJsonAndHtml) {
  MetricsConfig config;
  config.bitrate_bps = 500'000;
  config.data_bitrate_bps = 2'000'000;
  MetricsEngine engine(config);
  Record r;
  r.frame.frame = can::Frame::make_fd(0x040, std::vector<std::uint8_t>{0x5A}, false, true);
  r.frame.time_ns = 1 * kMs;
  engine.add(r);
  r.frame.frame = can::Frame::make_data(0x050, std::vector<std::uint8_t>{1});
  r.frame.time_ns = 2 * kMs;
  engine.add(r);
  const Metrics m = engine.finish();
  ReportContext ctx;
  ctx.inputs = {"fd.log"};
  ctx.metrics = &m;
  const nlohmann::json j = nlohmann::json::parse(report_json(ctx).dump());
  EXPECT_EQ(j["config"]["data_bitrate"], 2'000'000);
  EXPECT_EQ(j["config"]["fd_format"], "iso");
  EXPECT_EQ(j["bus"]["fd_frames"], 1);
  EXPECT_EQ(j["bus"]["brs_frames"], 1);
  EXPECT_EQ(j["bus"]["bits_nominal"], m.bus.bits_nominal);
  EXPECT_EQ(j["bus"]["bits_data"], 40);
  EXPECT_EQ(j["bus"]["bits_nominal"].get<std::uint64_t>() + j["bus"]["bits_data"].get<std::uint64_t>(),
            j["bus"]["bits_exact"].get<std::uint64_t>());
  EXPECT_EQ(j["ids"][0]["fd"], true);
  EXPECT_EQ(j["ids"][0]["brs"], true);
  EXPECT_EQ(j["ids"][1]["fd"], false);
  EXPECT_EQ(j["ids"][1]["brs"], false);
  const std::string html = report_html(ctx);
  EXPECT_NE(html.find("CAN FD data bitrate</th><td class=\"n\">2000000 bit/s"), std::string::npos);
  EXPECT_NE(html.find("<td data-sort=\"FD BRS\">FD BRS</td>"), std::string::npos);
  EXPECT_NE(html.find("<td data-sort=\"CAN\">CAN</td>"), std::string::npos);
  EXPECT_NE(summary_text(ctx).find("CAN FD: 1 frames (1 with BRS, data phase at 2000000 bit/s); bits "),
            std::string::npos);
}

// The HTML page: a failed check comes first, named from the DBC, with a link to the
// identifier's row; every in-page link has its element; a passing run has no failures.
std::set<std::string> ids_of(const std::string& html) {
  std::set<std::string> ids;
  static const std::regex kId(" id=\"([^\"]+)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), kId); it != std::sregex_iterator(); ++it)
    ids.insert((*it)[1].str());
  return ids;
}
std::vector<std::string> links_of(const std::string& html) {
  std::vector<std::string> links;
  static const std::regex kHref("href=\"#([^\"]+)\"");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), kHref); it != std::sregex_iterator(); ++it)
    links.push_back((*it)[1].str());
  return links;
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(ReportHtml, FailedChecksComeFirstNamedFromTheDbcWithEvidence) {
  const Metrics m = sample_metrics();
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  ctx.catalogue[message_key(0x20, false)] = {"TASK", "WHEEL1", std::nullopt};
  Check pass;
  pass.name = "bus.load_mean";
  pass.group = "bus";
  pass.passed = true;
  pass.limit = 0.5;
  Check fail;
  fail.name = "id.0x020.count_min";
  fail.group = "id.0x020";
  fail.detail = "1 frame < 5";
  ctx.checks = {pass, fail};
  const std::string html = report_html(ctx);
  const auto failures = html.find("<section id=\"failures\">");
  ASSERT_NE(failures, std::string::npos);
  EXPECT_LT(failures, html.find("<section id=\"bus\">"));
  EXPECT_NE(html.find("0x020 TASK: count_min: 1 frame &lt; 5 <a class=\"evidence\" href=\"#id-0x020\">"), std::string::npos);
  // In the identifiers' table the failing row is listed before 0x010.
  const auto ids = html.find("<table class=\"sortable\" id=\"ids\">");
  ASSERT_NE(ids, std::string::npos);
  EXPECT_LT(html.find("<tr id=\"id-0x020\" class=\"failing\"", ids), html.find("<tr id=\"id-0x010\"", ids));
  // The bus check's limit is a line on the load plot.
  EXPECT_NE(html.find("load_mean limit 50.0 %"), std::string::npos);
  const std::set<std::string> anchors = ids_of(html);
  for (const std::string& l : links_of(html)) EXPECT_TRUE(anchors.count(l)) << "link to #" << l << " has no element";

  ctx.checks = {pass};
  const std::string ok = report_html(ctx);
  EXPECT_EQ(ok.find("<section id=\"failures\">"), std::string::npos);
  EXPECT_EQ(ok.find("class=\"evidence\""), std::string::npos);
  EXPECT_EQ(ok.find("class=\"failing\""), std::string::npos);
}

TEST(ReportHtml, PeakWindowIsNeverBeforeTheStart) {
  // Frames from 2 ms on: the first 10 ms window (from 0) holds the peak and begins before
  // the first frame; the page shows it from 0 s, not "-0.001 s".
  MetricsEngine engine;
  Record r;
  r.frame.frame = can::Frame::make_data(0x10, std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6, 7, 8});
  for (int i = 0; i < 8; ++i) {
    r.frame.time_ns = 2 * kMs + i * 1'100 * kUs;
    engine.add(r);
  }
  r.frame.time_ns = 200 * kMs;
  engine.add(r);
  const Metrics m = engine.finish();
  ASSERT_LT(m.bus.windows[0].peak_start_ns, m.bus.start_ns);
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  const std::string html = report_html(ctx);
  EXPECT_EQ(html.find(">-0.0"), std::string::npos);
  EXPECT_EQ(html.find("e+0"), std::string::npos);
  EXPECT_NE(html.find("<td class=\"n\" data-sort=\"0\">0.000</td>"), std::string::npos);
}

TEST(ReportHtml, EveryIdentifierHasItsHistograms) {
  const Metrics m = sample_metrics();
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  const std::string html = report_html(ctx);
  EXPECT_NE(html.find("<div class=\"hists\" id=\"hist-0x010\">"), std::string::npos);
  EXPECT_NE(html.find("id=\"hist-0x010-period\""), std::string::npos);
  EXPECT_NE(html.find("id=\"hist-0x010-latency\""), std::string::npos);
  // 0x020 has one frame: no periods, and the page says so.
  EXPECT_EQ(html.find("id=\"hist-0x020-period\""), std::string::npos);
  EXPECT_NE(html.find("Fewer than two frames"), std::string::npos);
}

TEST(ReportHtml, SignalPlotsWithTheMarkersOfEveryTimeAxis) {
  // 0x010 frames for 1 s and an error frame at 0.5 s: the chosen signals are plotted over
  // time with the error frame as a fault marker, as on the load plot.
  MetricsEngine engine;
  Record r;
  r.frame.frame = can::Frame::make_data(0x10, std::vector<std::uint8_t>{1, 2});
  for (int i = 0; i <= 100; ++i) {
    r.frame.time_ns = i * 10 * kMs;
    engine.add(r);
  }
  Record e;
  e.frame.frame = can::Frame::make_error(CAN_ERR_PROT, {});
  e.frame.time_ns = 500 * kMs + kMs;
  engine.add(e);
  const Metrics m = engine.finish();
  ReportContext ctx;
  ctx.inputs = {"a.log"};
  ctx.metrics = &m;
  EXPECT_EQ(report_html(ctx).find("<section id=\"signals\">"), std::string::npos);  // none chosen
  ctx.plot_signals = {{"M10", "Speed"}, {"M10", "Mode"}, {"M11", "Gone"}};
  ctx.signals = {{"M10.Speed", "Speed", "rpm", false, {{0, 100}, {0.5, 250}, {1, 120}}},
                 {"M10.Mode", "Mode", "", true, {{0, 1}, {1, 1}}},
                 {"M11.Gone", "Gone", "V", false, {}}};
  const std::string html = report_html(ctx);
  const auto sec = html.find("<section id=\"signals\">");
  ASSERT_NE(sec, std::string::npos);
  const std::string s = html.substr(sec, html.find("</section>", sec) - sec);
  EXPECT_NE(s.find("Not on the bus: M11.Gone."), std::string::npos);
  EXPECT_NE(s.find("id=\"plot-signals-0\""), std::string::npos);
  EXPECT_NE(s.find("id=\"plot-signals-1\""), std::string::npos);  // the held Mode on its own
  EXPECT_EQ(s.find("id=\"plot-signals-2\""), std::string::npos);
  EXPECT_NE(s.find(">Speed [rpm]</text>"), std::string::npos);
  EXPECT_NE(s.find(">time since start [s]</text>"), std::string::npos);
  EXPECT_EQ(count_of(s, "class=\"marker fault\""), 2U);  // the error frame on both plots
  EXPECT_NE(s.find(" s: error frame (bus)"), std::string::npos) << s.substr(0, 400);
  const auto load = html.find("id=\"plot-load\"");
  EXPECT_NE(html.substr(load, html.find("</figure>", load) - load).find("class=\"marker fault\""), std::string::npos);
}

}  // namespace
}  // namespace hil::analyzer

namespace hil::analyzer {
namespace {

// report.html is written from pieces so that the page is never held twice: the pieces must
// give back exactly the text appended, and none may grow past its chunk size unless one
// appended text alone is longer.
TEST(TextChunks, PiecesJoinToTheAppendedTextAndStayWithinTheirChunkSize) {
  std::mt19937_64 rng(20261215);
  std::uniform_int_distribution<std::size_t> length(0, 300'000);
  TextChunks chunks;
  std::string expected;
  std::size_t longest_piece = 0;
  for (int i = 0; i < 40; ++i) {
    const std::size_t n = i == 17 ? TextChunks::kChunkBytes + 5 : length(rng);
    const std::string piece(n, static_cast<char>('a' + i % 26));
    chunks += piece;
    expected += piece;
    longest_piece = std::max(longest_piece, n);
  }
  EXPECT_EQ(chunks.joined(), expected);
  ASSERT_GT(chunks.chunks().size(), 1U);
  std::size_t over = 0;
  for (const std::string& c : chunks.chunks()) {
    EXPECT_LE(c.size(), std::max(TextChunks::kChunkBytes, longest_piece));
    over += c.size() > TextChunks::kChunkBytes ? 1 : 0;
  }
  EXPECT_EQ(over, 1U);  // only the one piece longer than a chunk stands alone above it
}

TEST(TextChunks, TheHtmlFromPiecesIsThePageOfOneString) {
  // A page that differs from its pieces would be caught here: compare the two ways.
  TextChunks a;
  a += "<p>";
  a += std::string(TextChunks::kChunkBytes, 'x');
  a += "</p>";
  EXPECT_EQ(a.chunks().size(), 3U);  // "<p>", the long piece, "</p>"
  EXPECT_EQ(a.joined(), "<p>" + std::string(TextChunks::kChunkBytes, 'x') + "</p>");
  EXPECT_NE(a.joined(), "<p>" + std::string(TextChunks::kChunkBytes - 1, 'x') + "</p>");
}

}  // namespace
}  // namespace hil::analyzer
