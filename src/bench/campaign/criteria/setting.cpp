// Readers and texts of the settings many criteria share (criteria/criterion.hpp).
#include <fmt/format.h>

#include "bench/campaign/criteria/criterion.hpp"

namespace hil::bench::criteria::setting {

std::optional<bool> flag(ReadContext& ctx, const YAML::Node& value, const std::string& path, const bool* /*previous*/) {
  const std::optional<bool> v = ctx.errors.boolean_value(value, path);
  if (!v || !*v) return std::nullopt;
  return true;
}

std::optional<double> number(ReadContext& ctx, const YAML::Node& value, const std::string& path, double lo,
                             double hi) {
  return ctx.errors.number_value(value, path, lo, hi);
}

std::optional<double> MessageLimits::limit_for(const std::string& name) const {
  if (auto it = limits.find(name); it != limits.end()) return it->second;
  if (auto it = limits.find("*"); it != limits.end()) return it->second;
  return std::nullopt;
}

bool known_message(ReadContext& ctx, const YAML::Node& at, const std::string& path, const std::string& name) {
  if (ctx.catalogue == nullptr) return true;
  std::vector<std::string> names;
  for (const can::Message& m : ctx.catalogue->db().messages) {
    if (m.name == name) return true;
    names.push_back(m.name);
  }
  ctx.errors.error(at, path, fmt::format("unknown message '{}'{}", name, yaml_input::did_you_mean(name, names)));
  return false;
}

std::optional<MessageLimits> message_limits(ReadContext& ctx, const YAML::Node& value, const std::string& path,
                                            const MessageLimits* previous) {
  MessageLimits out = previous ? *previous : MessageLimits{};
  if (!value.IsMap()) {
    ctx.errors.error(value, path, "expected a mapping of message name to limit in ms");
    return out;
  }
  for (const auto& kv : value) {
    const std::string k = kv.first.Scalar();
    if (k != "*") {
      if (!known_message(ctx, kv.first, path, k)) continue;
      if (ctx.catalogue != nullptr) {
        const can::Message& m = ctx.catalogue->message(k);
        if (!m.cycle_time_ms) {
          ctx.errors.error(kv.first, path,
                           fmt::format("message '{}' is not periodic (the DBC gives it no GenMsgCycleTime)", k));
          continue;
        }
      }
    }
    const std::optional<double> v = yaml_input::as_number(kv.second);
    if (!v || *v <= 0) {
      ctx.errors.error(kv.second, path + "." + k, "expected a positive number of ms");
      continue;
    }
    out.limits[k] = *v;
  }
  if (value.size() == 0) {
    ctx.errors.error(value, path, "expected at least one message (or \"*\" for every periodic message)");
    return std::nullopt;
  }
  return out;
}

std::string text(bool v) { return v ? "true" : "false"; }

std::string text(double v) { return format_number(v); }

std::string text(const MessageLimits& v) {
  std::string s;
  for (const auto& [k, lim] : v.limits) s += fmt::format("{}{}: {}", s.empty() ? "" : ", ", k, format_number(lim));
  return "{" + s + "}";
}

}  // namespace hil::bench::criteria::setting
