#include "can/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <system_error>
#include <iterator>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "can/file_syncer.hpp"

namespace hil::can {
namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::system_error(errno, std::generic_category(), what);
}

std::atomic<unsigned long> g_temporary_counter{0};

// A name beside `path` that no other file has now: PATH.KIND.PID.N.
std::string unique_name_beside(const std::string& path, const char* kind) {
  return fmt::format("{}.{}.{}.{}", path, kind, ::getpid(), g_temporary_counter.fetch_add(1));
}

}  // namespace

TemporaryFile create_temporary_beside(const std::string& path) {
  for (int attempt = 0;; ++attempt) {
    std::string name = unique_name_beside(path, "tmp");
    const int fd = ::open(name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) return {fd, std::move(name)};
    // A name taken by a file a killed run of the same pid left: take the next one.
    if (errno != EEXIST || attempt >= 1000) fail(fmt::format("{}: cannot create a temporary file", name));
  }
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  TemporaryFile t = create_temporary_beside(path_);
  temp_path_ = std::move(t.path);
  file_ = ::fdopen(t.fd, "wb");
  if (file_ == nullptr) {
    const int error = errno;
    ::close(t.fd);
    ::unlink(temp_path_.c_str());
    errno = error;
    fail(fmt::format("{}: fdopen", temp_path_));
  }
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      file_(other.file_),
      finished_(other.finished_),
      committed_(other.committed_) {
  other.file_ = nullptr;
  other.temp_path_.clear();
  other.committed_ = true;  // the moved-from object owns nothing to clean up
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
  if (file_ != nullptr) std::fclose(file_);
}

void AtomicFile::discard() noexcept {
  if (file_ != nullptr) {
    std::fclose(file_);  // the file is thrown away: its close status does not matter
    file_ = nullptr;
  }
  if (!committed_ && !temp_path_.empty()) {
    ::unlink(temp_path_.c_str());  // ENOENT after an earlier discard is fine
    temp_path_.clear();
  }
}

void AtomicFile::write(std::string_view text) {
  if (file_ == nullptr) throw std::logic_error(path_ + ": write after finish");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    fail(fmt::format("{}: cannot write", temp_path_));
  }
}

void AtomicFile::finish(FileSyncer* syncer) {
  if (finished_) return;
  if (file_ == nullptr) throw std::logic_error(path_ + ": finish after discard");
  if (std::fflush(file_) != 0) fail(fmt::format("{}: cannot write", temp_path_));
  if (syncer != nullptr) {
    syncer->sync_duplicate(::fileno(file_), temp_path_);  // synced through the open file
  } else if (::fsync(::fileno(file_)) != 0) {
    fail(fmt::format("{}: fsync", temp_path_));
  }
  const int closed = std::fclose(file_);
  file_ = nullptr;
  if (closed != 0) fail(fmt::format("{}: close", temp_path_));
  finished_ = true;
}

void AtomicFile::commit() {
  try {
    finish();
    if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
      fail(fmt::format("cannot rename {} to {}", temp_path_, path_));
    }
  } catch (...) {
    discard();  // no temporary is left behind a failure
    throw;
  }
  committed_ = true;
}

void write_file_atomically(const std::string& path, std::string_view content) {
  AtomicFile file(path);
  file.write(content);
  file.commit();
}

std::string AtomicFileSetError::holds_text(std::string_view set_name, std::string_view folder) const {
  switch (holds_) {
    case Holds::previous: return fmt::format("{} holds the previous {}", folder, set_name);
    case Holds::none: return fmt::format("{} holds no {} (there was none before)", folder, set_name);
    case Holds::mixed:
      return fmt::format("{} holds a mix of the previous and the new {}{}{}", folder, set_name, mix_.empty() ? "" : ": ",
                         mix_);
  }
  return {};
}

AtomicFileSetCalls AtomicFileSetCalls::system() {
  return {[](const char* from, const char* to) { return ::rename(from, to); },
          [](const char* from, const char* to) { return ::link(from, to); },
          [](const char* path) { return ::unlink(path); }};
}

AtomicFileSet::AtomicFileSet() : calls_(AtomicFileSetCalls::system()) {}

AtomicFileSet::~AtomicFileSet() { discard(); }

AtomicFile& AtomicFileSet::add(std::string path) {
  if (member_at_.count(path) != 0) throw std::invalid_argument(path + ": twice in one file set");
  files_.push_back(std::make_unique<AtomicFile>(std::move(path)));
  member_at_.emplace(files_.back()->path(), files_.size() - 1);
  return *files_.back();
}

void AtomicFileSet::leave_out(std::string path) { left_out_.push_back(std::move(path)); }

void AtomicFileSet::make_folders(const std::string& path) {
  std::string prefix;
  std::size_t at = 0;
  while (at < path.size()) {
    const std::size_t slash = path.find('/', at + 1);
    prefix = path.substr(0, slash);
    at = slash == std::string::npos ? path.size() : slash;
    if (prefix.empty() || prefix == "/" || prefix.back() == '/') continue;
    if (::mkdir(prefix.c_str(), 0777) == 0) {
      folders_.push_back(prefix);
      continue;
    }
    if (errno != EEXIST) fail(fmt::format("{}: cannot create the folder", prefix));
    struct stat st {};
    if (::stat(prefix.c_str(), &st) != 0) fail(fmt::format("{}: cannot create the folder", prefix));
    if (!S_ISDIR(st.st_mode)) {
      errno = ENOTDIR;
      fail(fmt::format("{}: cannot create the folder", prefix));
    }
  }
}

void AtomicFileSet::absorb(AtomicFileSet& other) {
  if (&other == this) return;
  for (auto& f : other.files_) {
    if (member_at_.count(f->path()) != 0) throw std::invalid_argument(f->path() + ": twice in one file set");
  }
  for (auto& f : other.files_) {
    files_.push_back(std::move(f));
    member_at_.emplace(files_.back()->path(), files_.size() - 1);
  }
  left_out_.insert(left_out_.end(), std::make_move_iterator(other.left_out_.begin()),
                   std::make_move_iterator(other.left_out_.end()));
  folders_.insert(folders_.end(), std::make_move_iterator(other.folders_.begin()),
                  std::make_move_iterator(other.folders_.end()));
  for (FileSyncer* s : other.absorbed_syncers_) wait_also_for(s);
  wait_also_for(other.syncer_);
  other.clear();
}

const std::string& AtomicFileSet::current_path(const std::string& path) const {
  const auto it = member_at_.find(path);
  return it == member_at_.end() ? path : files_[it->second]->temp_path();
}

const std::string& AtomicFileSet::destination(std::size_t i) const {
  return i < files_.size() ? files_[i]->path() : left_out_[i - files_.size()];
}

// What the places hold while nothing has been put in place: the previous set (a file at
// any of them), or none.
AtomicFileSetError::Holds AtomicFileSet::untouched_holds() const {
  for (std::size_t i = 0; i < files_.size() + left_out_.size(); ++i) {
    struct stat st {};
    if (::lstat(destination(i).c_str(), &st) == 0 && !S_ISDIR(st.st_mode)) return AtomicFileSetError::Holds::previous;
  }
  return AtomicFileSetError::Holds::none;
}

// The folders make_folders made, deepest first (a folder's path is longer than its
// parent's; sets absorbed from several threads list them in no such order); one that holds
// anything now stays.
void AtomicFileSet::remove_folders() noexcept {
  std::stable_sort(folders_.begin(), folders_.end(),
                   [](const std::string& a, const std::string& b) { return a.size() > b.size(); });
  for (const std::string& f : folders_) ::rmdir(f.c_str());  // ENOTEMPTY: kept
  folders_.clear();
}

void AtomicFileSet::clear() noexcept {
  files_.clear();
  member_at_.clear();
  left_out_.clear();
  folders_.clear();
  absorbed_syncers_.clear();
}

void AtomicFileSet::wait_also_for(FileSyncer* syncer) {
  if (syncer == nullptr || syncer == syncer_) return;
  if (std::find(absorbed_syncers_.begin(), absorbed_syncers_.end(), syncer) == absorbed_syncers_.end()) {
    absorbed_syncers_.push_back(syncer);
  }
}

AtomicFileSetError::Holds AtomicFileSet::discard() noexcept {
  for (auto& f : files_) f->discard();
  remove_folders();
  const AtomicFileSetError::Holds holds = untouched_holds();
  clear();
  return holds;
}

void AtomicFileSet::abandon(const std::system_error& cause) {
  const AtomicFileSetError::Holds holds = discard();
  throw AtomicFileSetError(cause.code(), cause.what(), holds);
}

void AtomicFileSet::prepare() {
  for (auto& f : files_) {
    try {
      f->finish(syncer_);
    } catch (const std::system_error& e) {
      abandon(e);
    }
  }
}

void AtomicFileSet::commit() {
  using Holds = AtomicFileSetError::Holds;
  prepare();  // 1. every member whole under its temporary name, and closed
  //             ... and synced: no rename before the syncs handed over are done.
  try {
    for (FileSyncer* s : absorbed_syncers_) s->wait();
    if (syncer_ != nullptr) syncer_->wait();
  } catch (const std::system_error& e) {
    abandon(e);
  }
  // Places 0 .. files_.size() - 1 get the new members; the rest (left_out_) lose their file.
  const std::size_t places = files_.size() + left_out_.size();
  const Holds untouched = untouched_holds();
  std::vector<std::string> backups(places);  // the previous file of each place, set aside
  std::vector<bool> moved(places, false);     // set aside by rename (no hard links there)
  std::vector<std::string> mix;               // the places that do not hold their previous file
  const auto give_up = [&](int error, const std::string& what) {
    for (auto& f : files_) f->discard();
    for (const std::string& b : backups)
      if (!b.empty()) calls_.unlink(b.c_str());  // a stray backup is harmless: not checked
    if (mix.empty()) remove_folders();
    std::string mix_text;
    for (std::size_t k = 0; k < mix.size() && k < 10; ++k) mix_text += (k ? "; " : "") + mix[k];
    if (mix.size() > 10) mix_text += fmt::format("; and {} more", mix.size() - 10);
    const Holds holds = mix.empty() ? untouched : Holds::mixed;
    clear();
    throw AtomicFileSetError(std::error_code(error, std::generic_category()), what, holds, std::move(mix_text));
  };
  // Where rename set the previous files aside, they go back (the places are vacant).
  const auto put_back_moved = [&](std::size_t upto) {
    for (std::size_t k = 0; k < upto; ++k) {
      if (!moved[k]) continue;
      if (calls_.rename(backups[k].c_str(), destination(k).c_str()) == 0) {
        backups[k].clear();
      } else {
        mix.push_back(fmt::format("{} is missing; the previous one is kept as {}", destination(k), backups[k]));
        backups[k].clear();  // kept: the only copy of the previous file
      }
    }
  };
  // 2. The previous files set aside under unique names; hard links keep them visible
  //    under their own names meanwhile (rename where the file system has no links). A
  //    folder at a place fails here, before anything is put in place.
  for (std::size_t i = 0; i < places; ++i) {
    const std::string& dest = destination(i);
    struct stat st {};
    if (::lstat(dest.c_str(), &st) != 0) {
      if (errno == ENOENT) continue;
      const int error = errno;
      put_back_moved(i);
      give_up(error, fmt::format("{}: cannot stat", dest));
    }
    if (S_ISDIR(st.st_mode)) {
      put_back_moved(i);
      give_up(EISDIR, i < files_.size() ? fmt::format("cannot rename {} to {}", files_[i]->temp_path(), dest)
                                        : fmt::format("cannot remove {}", dest));
    }
    std::string backup = unique_name_beside(dest, "old");
    if (calls_.link(dest.c_str(), backup.c_str()) != 0) {
      const int error = errno;
      if (error != EPERM && error != EOPNOTSUPP && error != EMLINK) {
        put_back_moved(i);
        give_up(error, fmt::format("cannot link {} to {}", dest, backup));
      }
      if (calls_.rename(dest.c_str(), backup.c_str()) != 0) {
        const int error2 = errno;
        put_back_moved(i);
        give_up(error2, fmt::format("cannot rename {} to {}", dest, backup));
      }
      moved[i] = true;
    }
    backups[i] = std::move(backup);
  }
  // 3. The new files into place and the left-out ones removed; a failure takes back what
  //    was done.
  for (std::size_t i = 0; i < places; ++i) {
    const std::string& dest = destination(i);
    std::string what;
    if (i < files_.size()) {
      if (calls_.rename(files_[i]->temp_path().c_str(), dest.c_str()) == 0) continue;
      what = fmt::format("cannot rename {} to {}", files_[i]->temp_path(), dest);
    } else {
      if (calls_.unlink(dest.c_str()) == 0 || errno == ENOENT) continue;
      what = fmt::format("cannot remove {}", dest);
    }
    const int error = errno;
    for (std::size_t k = 0; k < i; ++k) {  // done: a new file goes, the previous one comes back
      const std::string& back = destination(k);
      if (backups[k].empty()) {
        if (k < files_.size() && calls_.unlink(back.c_str()) != 0) {
          mix.push_back(fmt::format("{} holds the new file (there was none before)", back));
        }
      } else if (calls_.rename(backups[k].c_str(), back.c_str()) == 0) {
        backups[k].clear();
      } else {
        mix.push_back(k < files_.size()
                          ? fmt::format("{} holds the new file; the previous one is kept as {}", back, backups[k])
                          : fmt::format("{} is removed; the previous one is kept as {}", back, backups[k]));
        backups[k].clear();  // kept: the only copy of the previous file
      }
      moved[k] = false;
    }
    put_back_moved(places);  // not done: where rename set the previous file aside, it goes back
    give_up(error, what);
  }
  for (auto& f : files_) f->committed_ = true;
  for (const std::string& b : backups)
    if (!b.empty()) calls_.unlink(b.c_str());  // a stray backup is harmless: not checked
  clear();  // the folders made stay: they hold the set
}

}  // namespace hil::can
