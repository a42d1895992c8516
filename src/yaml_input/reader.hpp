#pragma once
// The one home of what every YAML reader of the product needs beyond yaml-cpp (campaigns,
// criteria, requirements, worlds): where a node is ("NAME:LINE:COL"), a scalar read as a
// number, an integer or a boolean without yaml-cpp's exceptions, the keys of a mapping
// that are not allowed, the nearest known name to a misspelt one ("did you mean"), and
// Collector, the reader that gathers every located error of a file instead of stopping
// at the first. Together with boundary.hpp (yaml-cpp's own exceptions) and
// duplicate_keys.hpp (repeated keys). Each file format keeps its own wording; the
// mechanics are here. Header-only and below every other library of ours.

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace hil::yaml_input {

/// A place in a file: 1-based line and column; 0 when unknown.
struct Place {
  int line = 0;
  int column = 0;
  bool known() const { return line > 0; }
};

inline Place place_of(const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.is_null()) return {};
  return {m.line + 1, m.column + 1};
}

/// "NAME:LINE:COL" of `place`, or "NAME" when the place is unknown.
inline std::string located(const std::string& name, Place place) {
  if (!place.known()) return name;
  return fmt::format("{}:{}:{}", name, place.line, place.column);
}

/// The text of a node for a message: a scalar as written, else "<mapping>", "<sequence>".
inline std::string scalar_text(const YAML::Node& n) {
  return n.IsScalar() ? n.Scalar() : n.IsMap() ? "<mapping>" : n.IsSequence() ? "<sequence>" : "";
}

/// A scalar read as a finite number; nullopt for anything else.
inline std::optional<double> as_number(const YAML::Node& n) {
  double v = 0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) return std::nullopt;
  return v;
}

/// A scalar read as an integer; nullopt for anything else.
inline std::optional<long long> as_integer(const YAML::Node& n) {
  long long v = 0;
  if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v)) return std::nullopt;
  return v;
}

/// A scalar read as true or false (YAML's spellings); nullopt for anything else.
inline std::optional<bool> as_boolean(const YAML::Node& n) {
  bool v = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) return std::nullopt;
  return v;
}

/// The two scalars read within a range (Collector::number, Collector::integer): how each
/// is read and what a message calls it.
template <typename T>
struct RangedScalar;
template <>
struct RangedScalar<double> {
  static constexpr const char* kind = "number";
  static constexpr const char* expected = "a number";
  static std::optional<double> read(const YAML::Node& n) { return as_number(n); }
};
template <>
struct RangedScalar<long long> {
  static constexpr const char* kind = "integer";
  static constexpr const char* expected = "an integer";
  static std::optional<long long> read(const YAML::Node& n) { return as_integer(n); }
};

/// "a, b, c": the allowed keys, for a message.
inline std::string key_list(const std::vector<std::string>& allowed) {
  std::string list;
  for (const std::string& a : allowed) list += fmt::format("{}{}", list.empty() ? "" : ", ", a);
  return list;
}

/// The key nodes of mapping `map` that are not in `allowed`, in document order.
inline std::vector<YAML::Node> unknown_keys(const YAML::Node& map, const std::vector<std::string>& allowed) {
  std::vector<YAML::Node> out;
  for (const auto& kv : map) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : scalar_text(kv.first);
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) out.push_back(kv.first);
  }
  return out;
}

/// Levenshtein distance (insertions, deletions and substitutions of one character).
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// The known name nearest to `wrong`, when it is near enough to be a slip: at most a third
/// of the name's length away (at least 1, at most 3 edits), the first such in `known` on a
/// tie. Empty when none is.
inline std::string nearest_name(std::string_view wrong, const std::vector<std::string>& known) {
  const std::size_t allowed = std::clamp<std::size_t>(wrong.size() / 3, 1, 3);
  std::string best;
  std::size_t best_d = allowed + 1;
  for (const std::string& k : known) {
    const std::size_t d = edit_distance(wrong, k);
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return best;
}

/// " (did you mean NAME?)" for the nearest known name, or "".
inline std::string did_you_mean(std::string_view wrong, const std::vector<std::string>& known) {
  const std::string near = nearest_name(wrong, known);
  return near.empty() ? std::string() : fmt::format(" (did you mean {}?)", near);
}

/// Collects located errors while a reader walks a document, every error of the file at
/// once: "FILE:LINE:COL: error: KEY: what". Never throws on bad content; the reader throws
/// its own error type with errors() at the end. Used by the campaign reader and by every
/// criterion's reader (bench/campaign/criteria/criterion.hpp).
class Collector {
 public:
  explicit Collector(std::string filename) : file_(std::move(filename)) {}

  const std::string& file() const { return file_; }

  void error(Place at, const std::string& key, const std::string& what) {
    if (!at.known()) {
      errors_.push_back(fmt::format("{}: error: {}: {}", file_, key, what));
    } else {
      errors_.push_back(fmt::format("{}: error: {}: {}", located(file_, at), key, what));
    }
  }
  void error(const YAML::Node& at, const std::string& key, const std::string& what) {
    error(place_of(at), key, what);
  }
  const std::vector<std::string>& errors() const { return errors_; }
  int line(const YAML::Node& n) const { return place_of(n).line; }
  /// "FILE:LINE:COL" of `at` (the file alone when unknown), for an error found later (once
  /// the catalogue is known).
  std::string where(const YAML::Node& at) const { return located(file_, place_of(at)); }

  /// True if `n` is a map; reports every key not in `allowed`.
  bool map(const YAML::Node& n, const std::string& key, std::initializer_list<const char*> allowed) {
    return map(n, key, std::vector<std::string>(allowed.begin(), allowed.end()));
  }
  bool map(const YAML::Node& n, const std::string& key, const std::vector<std::string>& allowed) {
    if (!n.IsMap()) {
      error(n, key, "expected a mapping");
      return false;
    }
    for (const YAML::Node& k : unknown_keys(n, allowed)) {
      error(k, key.empty() ? k.Scalar() : key + "." + k.Scalar(),
            fmt::format("unknown key (expected one of: {})", key_list(allowed)));
    }
    return true;
  }

  std::optional<double> number(const YAML::Node& m, const char* k, const std::string& path, double lo, double hi,
                               bool required = false) {
    return ranged<double>(m, k, path, lo, hi, required);
  }
  std::optional<double> number_value(const YAML::Node& n, const std::string& path, double lo, double hi) {
    return ranged_value<double>(n, path, lo, hi);
  }
  std::optional<long long> integer(const YAML::Node& m, const char* k, const std::string& path, long long lo,
                                   long long hi, bool required = false) {
    return ranged<long long>(m, k, path, lo, hi, required);
  }
  std::optional<long long> integer_value(const YAML::Node& n, const std::string& path, long long lo, long long hi) {
    return ranged_value<long long>(n, path, lo, hi);
  }

  std::optional<bool> boolean(const YAML::Node& m, const char* k, const std::string& path) {
    const YAML::Node n = m[k];
    if (!n) return std::nullopt;
    return boolean_value(n, join(path, k));
  }

  std::optional<bool> boolean_value(const YAML::Node& n, const std::string& path) {
    const std::optional<bool> v = as_boolean(n);
    if (!v) error(n, path, fmt::format("expected true or false, got '{}'", scalar_text(n)));
    return v;
  }

  std::optional<std::string> string(const YAML::Node& m, const char* k, const std::string& path,
                                    bool required = false) {
    const YAML::Node n = m[k];
    if (!n) {
      if (required) error(m, join(path, k), "required string missing");
      return std::nullopt;
    }
    if (!n.IsScalar()) {
      error(n, join(path, k), "expected a string");
      return std::nullopt;
    }
    return n.Scalar();
  }

  static std::string join(const std::string& path, const char* k) {
    return path.empty() ? std::string(k) : path + "." + k;
  }

 private:
  /// The one reader behind number() and integer(): a scalar of kind T within [lo, hi].
  template <typename T>
  std::optional<T> ranged(const YAML::Node& m, const char* k, const std::string& path, T lo, T hi, bool required) {
    const YAML::Node n = m[k];
    if (!n) {
      if (required) error(m, join(path, k), fmt::format("required {} missing", RangedScalar<T>::kind));
      return std::nullopt;
    }
    return ranged_value<T>(n, join(path, k), lo, hi);
  }
  template <typename T>
  std::optional<T> ranged_value(const YAML::Node& n, const std::string& path, T lo, T hi) {
    const std::optional<T> v = RangedScalar<T>::read(n);
    if (!v) {
      error(n, path, fmt::format("expected {}, got '{}'", RangedScalar<T>::expected, scalar_text(n)));
      return std::nullopt;
    }
    if (*v < lo || *v > hi) {
      error(n, path, fmt::format("{} is out of range [{}, {}]", *v, lo, hi));
      return std::nullopt;
    }
    return v;
  }

  std::string file_;
  std::vector<std::string> errors_;
};

}  // namespace hil::yaml_input
