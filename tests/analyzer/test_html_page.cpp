// The page around the plots: tables with failing rows first and sort keys, the page's
// script and dygraphs embedded (nothing from a network), zoom data that cannot end its
// script element.

#include "analyzer/html_page.hpp"

#include <gtest/gtest.h>

#include <cmath>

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
