#pragma once
// Output files that are either whole or absent. An AtomicFile writes into a temporary file
// beside its destination and renames it into place on commit(), after fsync; a run killed
// before commit leaves the previous file (or none) and at most a stray temporary, never a
// truncated report. Used for every report and whole-file output of the product.
//
// Temporaries are created by create_temporary_beside(): open(O_CREAT | O_EXCL, 0666), so
// the file gets the mode the process umask gives (0644 under 022) without any call that
// changes process-wide state (umask(2) is process-wide, and reports are written from
// worker threads). Their names, PATH.tmp.PID.N, are unique between processes and threads.
//
// An AtomicFileSet is a group of files in one folder that is replaced all together or not
// at all (a report set: report.json, junit.xml, report.html): every file is written and
// synced under its temporary name first; only then are the previous files set aside
// (hard links) and the new ones renamed into place; if any step fails, the renamed ones
// are taken back, the previous files restored and every temporary removed, and the error
// says which set the folder holds. A set may also name files it does not have
// (leave_out): a previous file there is removed with the same all-or-nothing rule, so no
// file of an earlier set stays beside the new one.

#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace hil::can {

/// A new, empty file beside `path`, open for writing.
struct TemporaryFile {
  int fd = -1;
  std::string path;
};

/// Creates PATH.tmp.PID.N with open(O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666) (N
/// counts per process; a name left by a killed run is skipped). Throws std::system_error
/// with errno and the path.
TemporaryFile create_temporary_beside(const std::string& path);

class AtomicFile {
 public:
  /// Creates the temporary file; throws std::system_error with errno and the path.
  explicit AtomicFile(std::string path);
  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&&) = delete;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  /// Removes the temporary file unless commit() succeeded.
  ~AtomicFile();

  void write(std::string_view text);
  /// The stdio stream of the temporary file, for writers that want one.
  std::FILE* stream() { return file_; }
  /// Flushes, syncs and renames the file into place; throws std::system_error on failure
  /// (the temporary is then removed).
  void commit();
  /// Flushes, syncs and closes the temporary without renaming it (AtomicFileSet).
  void finish();
  /// Removes the temporary now (idempotent).
  void discard() noexcept;

  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_path_; }

 private:
  std::string path_;
  std::string temp_path_;
  friend class AtomicFileSet;
  std::FILE* file_ = nullptr;
  bool finished_ = false;
  bool committed_ = false;
};

/// Writes `content` to `path` atomically.
void write_file_atomically(const std::string& path, std::string_view content);

/// The error of a failed AtomicFileSet::commit(): what failed (errno and path, as
/// std::system_error) and what the folder holds now.
class AtomicFileSetError : public std::system_error {
 public:
  enum class Holds { previous, none, mixed };
  AtomicFileSetError(std::error_code code, const std::string& what, Holds holds)
      : std::system_error(code, what), holds_(holds) {}
  Holds holds() const { return holds_; }
  /// "the folder holds the previous report set", "... no report set" (there was none
  /// before), or for a failed rollback "... a mix of the previous and the new report set";
  /// `folder` names the folder instead of "the folder".
  std::string holds_text(std::string_view set_name = "report set", std::string_view folder = "the folder") const;

 private:
  Holds holds_;
};

class AtomicFileSet {
 public:
  AtomicFileSet() = default;
  AtomicFileSet(const AtomicFileSet&) = delete;
  AtomicFileSet& operator=(const AtomicFileSet&) = delete;
  /// Removes every temporary unless commit() succeeded.
  ~AtomicFileSet() = default;

  /// A new member written to `path` (a temporary until commit()). The reference stays
  /// valid for the set's life. Throws std::system_error.
  AtomicFile& add(std::string path);
  /// A file the new set does not have: commit() removes a previous file at `path` along
  /// with putting the members in place, and a failure brings it back (no file there is
  /// fine; anything but a file there is a failure).
  void leave_out(std::string path);
  /// Finishes (flush, fsync, close) every member, then renames all into place. Throws
  /// AtomicFileSetError after undoing whatever it had done: the previous files are back,
  /// no temporary is left.
  void commit();
  /// Gives up after `cause` (say a write that failed before commit()): removes every
  /// temporary and throws AtomicFileSetError with cause's code and text and what the
  /// folder holds (the previous set, untouched).
  [[noreturn]] void abandon(const std::system_error& cause);
  std::size_t size() const { return files_.size(); }

 private:
  const std::string& destination(std::size_t i) const;  // members first, then left_out_
  AtomicFileSetError::Holds untouched_holds() const;
  std::vector<std::unique_ptr<AtomicFile>> files_;
  std::vector<std::string> left_out_;
};

}  // namespace hil::can
