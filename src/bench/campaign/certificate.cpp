#include "bench/campaign/certificate.hpp"

#include <fcntl.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <openssl/evp.h>

#include <array>
#include <ctime>
#include <cmath>
#include <cerrno>
#include <memory>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "can/unique_fd.hpp"
#include "can/atomic_file.hpp"

namespace hil::bench {

using nlohmann::json;

std::string sha256_file(const std::string& path) {
  can::UniqueFd fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (!fd.valid()) throw std::system_error(errno, std::generic_category(), fmt::format("{}: open", path));
  const std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error(fmt::format("{}: OpenSSL SHA-256 initialisation failed", path));
  }
  std::array<unsigned char, 65536> buf{};
  for (;;) {
    const ssize_t n = ::read(fd.get(), buf.data(), buf.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::generic_category(), fmt::format("{}: read", path));
    }
    if (n == 0) break;
    if (EVP_DigestUpdate(ctx.get(), buf.data(), static_cast<std::size_t>(n)) != 1) {
      throw std::runtime_error(fmt::format("{}: OpenSSL SHA-256 update failed", path));
    }
  }
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), md.data(), &len) != 1) {
    throw std::runtime_error(fmt::format("{}: OpenSSL SHA-256 finalisation failed", path));
  }
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) hex += fmt::format("{:02x}", md[i]);
  return hex;
}

json host_json() {
  struct utsname u {};
  if (::uname(&u) != 0) throw std::system_error(errno, std::generic_category(), "uname");
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  if (::gmtime_r(&t, &tm) == nullptr) throw std::system_error(errno, std::generic_category(), "gmtime_r");
  return {{"hostname", u.nodename},
          {"kernel", fmt::format("{} {} {}", u.sysname, u.release, u.version)},
          {"machine", u.machine},
          {"written_utc", fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                                      tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec)}};
}

json criterion_json(const CriterionResult& c) {
  auto number = [](double v) { return std::isfinite(v) ? json(v) : json("inf"); };
  return {{"criterion", c.name},         {"verdict", verdict_name(c.verdict)}, {"passed", c.passed()},
          {"measured", number(c.measured)}, {"uncertainty", number(c.uncertainty)}, {"limit", number(c.limit)},
          {"unit", c.unit},              {"evidence", c.evidence}};
}

json certificate_json(const CertificateInput& in, const CampaignResult& result) {
  json scenarios = json::array();
  json failed = json::array();
  json inconclusive = json::array();
  for (const auto& stored : result.scenarios) {
    ScenarioResult storage;
    const ScenarioResult& s = with_details(stored, storage);  // its messages
    json criteria = json::array();
    for (const auto& c : s.criteria) {
      criteria.push_back(criterion_json(c));
      if (c.verdict == Verdict::fail) failed.push_back(fmt::format("{}: {}: {}", s.name, c.name, c.evidence));
      if (c.verdict == Verdict::inconclusive) {
        inconclusive.push_back(fmt::format("{}: {}: measured {}: {}", s.name, c.name, format_measure(c), c.evidence));
      }
    }
    if (!s.error.empty()) failed.push_back(fmt::format("{}: could not run: {}", s.name, s.error));
    json messages = json::array();
    for (const auto& m : s.messages) messages.push_back(message_timing_json(m));
    scenarios.push_back({{"name", s.name},
                         {"verdict", verdict_name(s.verdict)},
                         {"error", s.error},
                         {"sim_s", s.sim_s},
                         {"wall_s", s.wall_s},
                         {"criteria", criteria},
                         {"realtime",
                          {{"lateness_mean_ms", s.lateness_mean_ms},
                           {"lateness_max_ms", s.lateness_max_ms},
                           {"late_events_1ms", s.late_events_1ms},
                           {"events", s.paced_events}}},
                         {"host_timing", host_timing_json(s.host)},
                         {"bus",
                          {{"frames", s.frames},
                           {"error_frames", s.error_frames},
                           {"load_mean_pct", s.bus_load_mean_pct},
                           {"load_peak_100ms_pct", s.bus_load_peak_pct},
                           {"messages", messages}}}});
  }
  return {{"format", "hilbench-certificate/1"},
          {"verdict", verdict_name(result.verdict())},
          {"failed", failed},
          {"inconclusive", inconclusive},
          {"firmware",
           {{"command", in.firmware_command}, {"path", in.firmware_path}, {"sha256", sha256_file(in.firmware_path)}}},
          {"node", in.node},
          {"campaign",
           {{"name", result.campaign}, {"path", in.campaign_path}, {"sha256", sha256_file(in.campaign_path)}}},
          {"dbc", in.dbc_path.empty() ? json(nullptr) : json{{"path", in.dbc_path}, {"sha256", sha256_file(in.dbc_path)}}},
          {"host", host_json()},
          {"bench", in.bench_version},
          {"scenarios", scenarios}};
}

void write_certificate(const json& certificate, const std::string& path) {
  can::AtomicFile f(path);
  f.write(certificate.dump(2) + "\n");
  f.commit();
}

}  // namespace hil::bench
