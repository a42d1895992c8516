#include "bench/campaign/detail_store.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "can/atomic_file.hpp"

namespace hil::bench {
namespace {

[[noreturn]] void fail(int error, const std::string& what) { throw std::system_error(error, std::generic_category(), what); }

// A nameless file in `folder`, open for reading and writing: O_TMPFILE, or where the file
// system has none, a temporary (PATH.tmp.PID.N, which a later run removes if this one is
// killed in between) unlinked at once.
can::UniqueFd nameless_file(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return can::UniqueFd(fd);
  if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL) {
    fail(errno, fmt::format("{}: cannot create a temporary file for the scenarios' details", folder));
  }
  const can::TemporaryFile t =
      can::create_temporary_beside((std::filesystem::path(folder) / "summary.json").string());
  can::UniqueFd written(t.fd);
  can::UniqueFd rw(::open(t.path.c_str(), O_RDWR | O_CLOEXEC));
  const int error = errno;
  if (::unlink(t.path.c_str()) != 0) fail(errno, fmt::format("{}: cannot remove", t.path));
  if (!rw.valid()) fail(error, fmt::format("{}: cannot open", t.path));
  return rw;
}

}  // namespace

std::shared_ptr<DetailStore> DetailStore::open(const std::string& folder, Calls calls) {
  return std::shared_ptr<DetailStore>(new DetailStore(folder, nameless_file(folder), calls));
}

std::uint64_t DetailStore::size() const {
  std::lock_guard lock(mu_);
  return end_;
}

void DetailStore::keep(ScenarioResult& s) {
  if (s.stored) return;  // already here
  const std::vector<std::uint8_t> record = nlohmann::json::to_cbor(scenario_record_json(s));
  std::uint64_t at = 0;
  {
    // Each record is written whole at its own offset; the offset is taken under the lock,
    // so scenarios ending side by side never interleave.
    std::lock_guard lock(mu_);
    at = end_;
    std::size_t done = 0;
    while (done < record.size()) {
      const ssize_t n = calls_.pwrite(fd_.get(), record.data() + done, record.size() - done,
                                      static_cast<off_t>(at + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        fail(n < 0 ? errno : EIO, fmt::format("{}: cannot write the details of scenario '{}' to a temporary file", folder_, s.name));
      }
      done += static_cast<std::size_t>(n);
    }
    end_ = at + record.size();
  }
  StoredDetails where{shared_from_this(), at, record.size(), bus_load_series_max_pct(s)};
  ScenarioResult gone;
  move_details(s, gone);
  s.criteria.shrink_to_fit();  // kept to the end of the campaign: no spare room
  s.stored = std::move(where);
}

ScenarioResult DetailStore::details(const ScenarioResult& kept) const {
  ScenarioResult full = kept;
  if (!kept.stored) return full;
  const StoredDetails& at = *kept.stored;
  std::vector<std::uint8_t> record(at.size);
  std::size_t done = 0;
  while (done < record.size()) {
    const ssize_t n = calls_.pread(fd_.get(), record.data() + done, record.size() - done,
                                   static_cast<off_t>(at.offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      fail(n < 0 ? errno : EIO, fmt::format("{}: cannot read the details of scenario '{}' back from a temporary file", folder_, kept.name));
    }
    done += static_cast<std::size_t>(n);
  }
  ScenarioResult read;
  try {
    read = scenario_from_json(nlohmann::json::from_cbor(record));
  } catch (const std::exception& e) {
    throw std::runtime_error(fmt::format("{}: the details of scenario '{}' do not read back: {}", folder_, kept.name, e.what()));
  }
  move_details(read, full);
  full.stored.reset();
  return full;
}

}  // namespace hil::bench
