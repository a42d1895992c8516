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
// An AtomicFileSet is a group of files replaced all together or not at all (a report set:
// report.json, junit.xml, report.html; or a whole run: a campaign's files and every
// scenario folder's). Its members may lie in any folders of one file system each (a
// member is renamed within its own folder). Every file is written and synced under its
// temporary name first (prepare(): the temporaries are then closed, so a set of thousands
// of files holds no descriptor and no content in memory); only then are the previous
// files set aside (hard links) and the new ones renamed into place; if any step fails, the
// renamed ones are taken back, the previous files restored, every temporary removed and
// every folder the set made removed again, and the error says what the folders hold. A
// set may also name files it does not have (leave_out): a previous file there is removed
// with the same all-or-nothing rule, so no file of an earlier set stays beside the new
// one. Sets made apart (one per scenario, on their own threads) are joined into one
// (absorb) and committed in one step.
//
// A set given a FileSyncer (set_syncer) hands each member's sync to the syncer's thread
// when it is finished (prepare, or AtomicFile::finish(syncer) earlier) instead of waiting
// for fsync(2) in line; commit() waits for the syncer before any rename, so the order on
// disk is the same: every member's data synced, then the renames. A failed sync fails the
// commit like a failed write: nothing is put in place, and the error names the file.
//
// The residual case: once every temporary is written, the rename phase can still fail
// (rename(2): EIO, EROFS after the file system turned read-only, ENOSPC or EDQUOT where a
// folder must grow, EACCES or EPERM when a folder's permissions changed meanwhile, ENOENT
// when something else removed a temporary). The renames done so far are then undone by
// renaming the kept previous files back, which can fail for the same reasons; only then
// does the folder hold a mix, and the error names each file that holds the new content
// and where its previous one is kept. A process killed (SIGKILL, power loss) within the
// rename phase leaves a mix too, with the previous files of the places done so far kept
// beside them as PATH.old.PID.N; a kill before it leaves the previous files and
// temporaries (PATH.tmp.PID.N) only. The folders are not synced after the renames: a
// power loss soon after a commit may undo some of them, each file still whole.

#include <cstdio>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

namespace hil::can {

class FileSyncer;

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
  /// Flushes, syncs and closes the temporary without renaming it (AtomicFileSet); with
  /// `syncer`, closes it and leaves the sync to the syncer's thread (its wait() says when
  /// it is done, and whether it failed).
  void finish(FileSyncer* syncer = nullptr);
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
  AtomicFileSetError(std::error_code code, const std::string& what, Holds holds, std::string mix = {})
      : std::system_error(code, what), holds_(holds), mix_(std::move(mix)) {}
  Holds holds() const { return holds_; }
  /// "the folder holds the previous report set", "... no report set" (there was none
  /// before), or for a failed rollback "... a mix of the previous and the new report set: "
  /// and which file holds what (mix()); `folder` names the folder instead of "the folder".
  std::string holds_text(std::string_view set_name = "report set", std::string_view folder = "the folder") const;
  /// After a failed rollback: each place that does not hold its previous file ("P holds
  /// the new file; the previous one is kept as P.old.PID.N"), at most 10 of them named.
  const std::string& mix() const { return mix_; }

 private:
  Holds holds_;
  std::string mix_;
};

/// The system calls of AtomicFileSet's commit, one seam so tests can make them fail.
struct AtomicFileSetCalls {
  std::function<int(const char* from, const char* to)> rename;
  std::function<int(const char* from, const char* to)> link;
  std::function<int(const char* path)> unlink;
  /// ::rename, ::link and ::unlink.
  static AtomicFileSetCalls system();
};

class AtomicFileSet {
 public:
  AtomicFileSet();
  AtomicFileSet(const AtomicFileSet&) = delete;
  AtomicFileSet& operator=(const AtomicFileSet&) = delete;
  /// Removes every temporary and every folder the set made, unless commit() succeeded.
  ~AtomicFileSet();

  /// A new member written to `path` (a temporary until commit()). The reference stays
  /// valid for the set's life. Throws std::system_error.
  AtomicFile& add(std::string path);
  /// A file the new set does not have: commit() removes a previous file at `path` along
  /// with putting the members in place, and a failure brings it back (no file there is
  /// fine; a folder there is a failure).
  void leave_out(std::string path);
  /// Makes folder `path` and any missing parent (mode 0777 less the umask), remembering
  /// the ones it made: a failure of the set (or the set's end without a commit) removes
  /// them again when they are empty. Throws std::system_error with errno and the path.
  void make_folders(const std::string& path);
  /// Finishes (flush, fsync, close) every member: the set then holds no descriptor (with a
  /// syncer, the syncs are handed to it: commit() waits for them). Throws
  /// AtomicFileSetError after discarding the set (the folders hold what they held).
  void prepare();
  /// Members' syncs go to `syncer` (which outlives the set) from now on; commit() waits
  /// for it before it renames anything. Null: each member is synced in line.
  void set_syncer(FileSyncer* syncer) { syncer_ = syncer; }
  FileSyncer* syncer() const { return syncer_; }
  /// Takes every member, left-out place and made folder of `other` (prepared or not),
  /// which is left empty; commit() then puts them in place with this set's own (after
  /// waiting for `other`'s syncer too).
  void absorb(AtomicFileSet& other);
  /// Where the content that commit() puts at `path` is now: the temporary of the member
  /// at `path`, or `path` itself when no member is there.
  const std::string& current_path(const std::string& path) const;
  /// prepare(), waits for the syncs handed over, then renames all into place. Throws
  /// AtomicFileSetError (a failed sync: "PATH: fsync" with its errno) after undoing
  /// whatever it had done: the previous files are back, no temporary is left, the folders
  /// it made are gone. After a success the set is empty (and may be used again).
  void commit();
  /// Gives up after `cause` (say a write that failed before commit()): discards the set
  /// and throws AtomicFileSetError with cause's code and text and what the folder holds
  /// (the previous set, untouched).
  [[noreturn]] void abandon(const std::system_error& cause);
  /// Removes every temporary and every folder the set made (noexcept: a failed removal
  /// leaves a stray temporary, never a report); returns what the set's places hold.
  AtomicFileSetError::Holds discard() noexcept;
  std::size_t size() const { return files_.size(); }
  /// Replaces the system calls of commit() (tests).
  void set_calls(AtomicFileSetCalls calls) { calls_ = std::move(calls); }

 private:
  const std::string& destination(std::size_t i) const;  // members first, then left_out_
  AtomicFileSetError::Holds untouched_holds() const;
  void remove_folders() noexcept;
  void clear() noexcept;
  void wait_also_for(FileSyncer* syncer);
  std::vector<std::unique_ptr<AtomicFile>> files_;
  std::unordered_map<std::string, std::size_t> member_at_;  // destination -> index in files_
  std::vector<std::string> left_out_;
  std::vector<std::string> folders_;  // made by make_folders, in the order made
  AtomicFileSetCalls calls_;
  FileSyncer* syncer_ = nullptr;
  std::vector<FileSyncer*> absorbed_syncers_;  // of absorbed sets, waited for too
};

}  // namespace hil::can
