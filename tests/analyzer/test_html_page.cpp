// The page around the plots: tables with failing rows first and sort keys, the page's
// script and dygraphs embedded (nothing from a network), zoom data that cannot end its
// script element.

#include "analyzer/html_page.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace hil::analyzer::html {
namespace {

Table sample_table() {
  Table t;
  t.id = "ids";
  t.columns = {{"name", false}, {"period [ms]", true}};
  Row a, b, c;
  a.cells = {Cell::text("ALPHA"), Cell::number(10.0, 1)};
  b.cells = {Cell::text("BETA"), Cell::number(25.5, 1)};
  b.failing = true;
  b.why = "period 25.5 ms > 10 ms";
  b.detail = "hist-beta";
  c.cells = {Cell::text("GAMMA"), Cell::blank()};
  t.rows = {a, b, c};
  return t;
}

TEST(HtmlPage, FailingRowsComeFirstAndAreMarked) {
  const std::string html = render(sample_table());
  const auto beta = html.find("BETA"), alpha = html.find("ALPHA"), gamma = html.find("GAMMA");
  ASSERT_NE(beta, std::string::npos);
  EXPECT_LT(beta, alpha);
  EXPECT_LT(alpha, gamma);
  EXPECT_NE(html.find("<tr class=\"failing\" data-detail=\"hist-beta\" title=\"period 25.5 ms &gt; 10 ms\">"),
            std::string::npos);
  EXPECT_NE(html.find("&#9888; FAIL"), std::string::npos);
  EXPECT_NE(html.find("<a href=\"#hist-beta\">histogram</a>"), std::string::npos);
  EXPECT_NE(html.find("<div class=\"detail\" id=\"ids-detail\" hidden>"), std::string::npos);
}

TEST(HtmlPage, WithoutFailuresNoRowIsMarked) {
  Table t = sample_table();
  t.rows[1].failing = false;
  const std::string html = render(t);
  EXPECT_EQ(html.find("FAIL"), std::string::npos);
  EXPECT_LT(html.find("ALPHA"), html.find("BETA"));  // the given order
}

TEST(HtmlPage, CellsCarryTheirSortKeys) {
  const std::string html = render(sample_table());
  EXPECT_NE(html.find("data-sort=\"25.5\""), std::string::npos);
  EXPECT_NE(html.find("<th data-type=\"number\" class=\"n\">period [ms]</th>"), std::string::npos);
  EXPECT_NE(html.find("data-sort=\"ALPHA\""), std::string::npos);
  EXPECT_FALSE(Cell::number(std::nan(""), 2).sort.has_value());
}

TEST(HtmlPage, TheFilterBoxIsHiddenUntilTheScriptRuns) {
  Table t = sample_table();
  EXPECT_NE(render(t).find("id=\"ids-filter\" type=\"search\""), std::string::npos);
  t.filter = false;
  EXPECT_EQ(render(t).find("ids-filter"), std::string::npos);
}

TEST(HtmlPage, ThePageEmbedsItsScriptsAndLoadsNothing) {
  const std::string page = page_open("r") + page_close();
  ASSERT_FALSE(embedded_dygraphs().empty()) << "built without " << embedded_dygraphs_source();
  EXPECT_NE(page.find("Dygraph"), std::string::npos);
  EXPECT_NE(page.find("table.sortable"), std::string::npos);  // the page's own script
  EXPECT_EQ(page.find("sourceMappingURL"), std::string::npos);
  EXPECT_EQ(page.find("src=\"http"), std::string::npos);
  EXPECT_EQ(page.find("href=\"http"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);
}

TEST(HtmlPage, ZoomDataCannotEndItsScriptElement) {
  ZoomData z{"plot", {"t", "</script><b>"}, {{0.0, 1.0}, {1.0, std::nan("")}}, "x", "y"};
  const std::string s = render(z);
  EXPECT_EQ(s.find("</script><b>"), std::string::npos);
  EXPECT_NE(s.find("<\\/script>"), std::string::npos);
  EXPECT_NE(s.find("[1.0,null]"), std::string::npos);
  EXPECT_NE(s.find("data-plot=\"plot\""), std::string::npos);
}

// The zoom data's JSON as a whole nlohmann::json value dumps it: what render writes
// without a value per row.
std::string dumped_whole(const ZoomData& d) {
  nlohmann::json j;
  j["labels"] = d.labels;
  j["xlabel"] = d.x_label;
  j["ylabel"] = d.y_label;
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : d.rows) {
    nlohmann::json row = nlohmann::json::array();
    for (const double v : r) row.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr));
    rows.push_back(std::move(row));
  }
  j["rows"] = std::move(rows);
  return j.dump();
}

TEST(HtmlPage, ZoomDataIsTheJsonOfTheWholeValueNumberForNumber) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-320, 308);
  const double specials[] = {0.0, -0.0, 1.0, 1e15, 1e16, 1e-5, 1e-4, 123456789012345678.0, 5e-324,
                             std::numeric_limits<double>::max(), std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(), std::nan("")};
  for (int k = 0; k < 20; ++k) {
    ZoomData z{"p" + std::to_string(k), {"time [s]", "a \"b\" \u00e9"}, {}, "x [s]", "y \\ z"};
    for (int r = 0; r < k * 7; ++r) {
      std::vector<double> row;
      for (int i = 0; i < 1 + k % 4; ++i) {
        const int pick = static_cast<int>(rng() % 20);
        row.push_back(pick < 13 ? specials[pick] : std::ldexp(unit(rng), exponent(rng) / 4));
      }
      z.rows.push_back(std::move(row));
    }
    const std::string page = render(z);
    const std::string json_text = dumped_whole(z);
    EXPECT_NE(page.find(">" + json_text + "</script>"), std::string::npos) << json_text.substr(0, 200);
  }
  // An infinity is null, as a NaN is: not a number the JSON cannot hold.
  const std::string inf = render(ZoomData{"q", {"t", "v"}, {{1.0, std::numeric_limits<double>::infinity()}}, "x", "y"});
  EXPECT_NE(inf.find("[[1.0,null]]"), std::string::npos);
  EXPECT_EQ(inf.find("inf"), std::string::npos);
}

TEST(HtmlPage, PrefixedIdsStayUniqueAndLinked) {
  const std::string body = render(sample_table()) +
                           "<a href=\"#hist-beta\">x</a><p>quote &quot; id=&quot;text&quot;</p>"
                           "<g clip-path=\"url(#c)\"></g><script class=\"zoom-data\" data-plot=\"p\"></script>";
  const std::string out = prefix_ids(body, "bus-can0-");
  EXPECT_NE(out.find("<table class=\"sortable\" id=\"bus-can0-ids\">"), std::string::npos);
  EXPECT_NE(out.find("id=\"bus-can0-ids-detail\""), std::string::npos);
  EXPECT_NE(out.find("data-detail=\"bus-can0-hist-beta\""), std::string::npos);
  EXPECT_NE(out.find("href=\"#bus-can0-hist-beta\""), std::string::npos);
  EXPECT_NE(out.find("url(#bus-can0-c)"), std::string::npos);
  EXPECT_NE(out.find("data-plot=\"bus-can0-p\""), std::string::npos);
  EXPECT_NE(out.find("id=&quot;text&quot;"), std::string::npos);  // text is left alone
  EXPECT_EQ(prefix_ids(body, ""), body);
}

}  // namespace
}  // namespace hil::analyzer::html
