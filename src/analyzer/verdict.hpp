#pragma once
// A verdict and the decision rule every timing verdict is given by (docs/verdicts.md).
// Shared by the bench's criteria and reports and the analyzer: header only, no CAN.
//
// Decision rule with guard bands (ISO 14253-1, ILAC-G8) for an upper limit: conformance is
// proven when measured + U <= limit, non-conformance when measured - U > limit; in between
// the measurement cannot tell and the verdict is inconclusive. U = 0 gives the plain
// comparison measured <= limit.

#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>

namespace hil {

enum class Verdict : std::uint8_t { pass, fail, inconclusive };

/// "pass", "fail", "inconclusive": the word of summary.json and certificate.json.
constexpr std::string_view verdict_name(Verdict v) {
  switch (v) {
    case Verdict::pass: return "pass";
    case Verdict::fail: return "fail";
    case Verdict::inconclusive: return "inconclusive";
  }
  return "fail";
}

/// "PASS", "FAIL", "INCONCLUSIVE": the word of the console, JUnit and HTML.
constexpr std::string_view verdict_label(Verdict v) {
  switch (v) {
    case Verdict::pass: return "PASS";
    case Verdict::fail: return "FAIL";
    case Verdict::inconclusive: return "INCONCLUSIVE";
  }
  return "FAIL";
}

constexpr std::optional<Verdict> verdict_from_name(std::string_view s) {
  if (s == "pass") return Verdict::pass;
  if (s == "fail") return Verdict::fail;
  if (s == "inconclusive") return Verdict::inconclusive;
  return std::nullopt;
}

/// The guard-band rule for `measured` <= `limit` with expanded uncertainty `u` >= 0.
/// A measurement that is not a number (NaN) proves nothing: inconclusive. An infinite
/// measurement (nothing seen) fails.
inline Verdict decide_at_most(double measured, double u, double limit) {
  if (std::isnan(measured) || std::isnan(u)) return Verdict::inconclusive;
  if (u < 0) u = -u;
  if (measured + u <= limit) return Verdict::pass;
  if (measured - u > limit) return Verdict::fail;
  return Verdict::inconclusive;
}

/// The same rule for `measured` >= `limit` (a clearance that must be kept).
inline Verdict decide_at_least(double measured, double u, double limit) {
  if (std::isnan(measured) || std::isnan(u)) return Verdict::inconclusive;
  if (u < 0) u = -u;
  if (measured - u >= limit) return Verdict::pass;
  if (measured + u < limit) return Verdict::fail;
  return Verdict::inconclusive;
}

/// The verdict of several: any fail fails; else any inconclusive is inconclusive; else pass.
constexpr Verdict worst(Verdict a, Verdict b) {
  if (a == Verdict::fail || b == Verdict::fail) return Verdict::fail;
  if (a == Verdict::inconclusive || b == Verdict::inconclusive) return Verdict::inconclusive;
  return Verdict::pass;
}

}  // namespace hil
