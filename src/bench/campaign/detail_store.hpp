#pragma once
// Finished scenarios' details, kept on disk while the campaign runs instead of in memory.
//
// Of a finished scenario the campaign's reports need two kinds of thing. The tables of
// every report (report.html's verdict table, junit.xml, the terminal's summary) show its
// verdicts (criterion, measured value, U, limit, unit, one line of evidence) and its
// figures (frames, load mean and peak, simulated and wall time, real-time and host
// timing): a few hundred bytes per criterion. Its own entry alone (its section of
// report.html, its object in summary.json, its messages in certificate.json) shows its
// details (ScenarioResult::move_details): the path, the bus load series, the events, the
// per-message figures with their histograms, the signal traces, the floor plan and the
// decoded frames around each verdict that did not pass, tens to hundreds of KB that grow
// with the scenario's length and bus traffic. Held for every scenario until the reports
// were written, they made a campaign's memory grow with its number of scenarios.
//
// A DetailStore takes the details out of a result when its scenario ends: its whole entry
// (the summary.json object, as CBOR, which keeps every double bit for bit, NaN and
// infinities too) is appended to one nameless temporary file in the output folder
// (O_TMPFILE; where the file system has none, a temporary unlinked at once), and the
// result keeps where it is. The file has no name in the folder, so the run's
// all-or-nothing set (RunFiles) is untouched and nothing stays behind however the process
// ends; the run holds one descriptor for it. The report writers read each scenario's
// details back while they write its part, one scenario at a time (with_details).

#include <unistd.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "bench/campaign/results.hpp"
#include "can/unique_fd.hpp"

namespace hil::bench {

/// The system calls of a DetailStore, one seam so tests can make them fail.
struct DetailStoreCalls {
  ssize_t (*pwrite)(int fd, const void* buf, std::size_t n, off_t at) = &::pwrite;
  ssize_t (*pread)(int fd, void* buf, std::size_t n, off_t at) = &::pread;
};

class DetailStore : public std::enable_shared_from_this<DetailStore> {
 public:
  using Calls = DetailStoreCalls;

  /// A store in `folder` (which must exist). Throws std::system_error with errno and the
  /// folder.
  static std::shared_ptr<DetailStore> open(const std::string& folder, Calls calls = {});
  DetailStore(const DetailStore&) = delete;
  DetailStore& operator=(const DetailStore&) = delete;

  /// Writes `s`'s entry to the file and drops its details from it (it keeps where they
  /// are: ScenarioResult::stored). Thread-safe. Throws std::system_error (a full disk):
  /// `s` is then unchanged.
  void keep(ScenarioResult& s);
  /// A copy of `kept` with its details read back. Thread-safe. Throws std::system_error
  /// (errno and the folder), std::runtime_error when the record does not read back.
  ScenarioResult details(const ScenarioResult& kept) const;

  const std::string& folder() const { return folder_; }
  /// Bytes written so far.
  std::uint64_t size() const;

 private:
  DetailStore(std::string folder, can::UniqueFd fd, Calls calls)
      : folder_(std::move(folder)), fd_(std::move(fd)), calls_(calls) {}
  std::string folder_;
  can::UniqueFd fd_;
  Calls calls_;
  mutable std::mutex mu_;
  std::uint64_t end_ = 0;  // where the next record goes
};

}  // namespace hil::bench
