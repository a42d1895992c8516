#include "can/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <system_error>
#include <utility>

#include <fmt/format.h>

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

void AtomicFile::finish() {
  if (finished_) return;
  if (file_ == nullptr) throw std::logic_error(path_ + ": finish after discard");
  if (std::fflush(file_) != 0) fail(fmt::format("{}: cannot write", temp_path_));
  if (::fsync(::fileno(file_)) != 0) fail(fmt::format("{}: fsync", temp_path_));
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
    case Holds::mixed: return fmt::format("{} holds a mix of the previous and the new {}", folder, set_name);
  }
  return {};
}

AtomicFile& AtomicFileSet::add(std::string path) {
  files_.push_back(std::make_unique<AtomicFile>(std::move(path)));
  return *files_.back();
}

void AtomicFileSet::leave_out(std::string path) { left_out_.push_back(std::move(path)); }

const std::string& AtomicFileSet::destination(std::size_t i) const {
  return i < files_.size() ? files_[i]->path() : left_out_[i - files_.size()];
}

// What the folder holds while nothing has been put in place: the previous set (a file at
// any of the set's places), or none.
AtomicFileSetError::Holds AtomicFileSet::untouched_holds() const {
  for (std::size_t i = 0; i < files_.size() + left_out_.size(); ++i) {
    struct stat st {};
    if (::lstat(destination(i).c_str(), &st) == 0 && S_ISREG(st.st_mode)) return AtomicFileSetError::Holds::previous;
  }
  return AtomicFileSetError::Holds::none;
}

void AtomicFileSet::abandon(const std::system_error& cause) {
  for (auto& f : files_) f->discard();
  throw AtomicFileSetError(cause.code(), cause.what(), untouched_holds());
}

void AtomicFileSet::commit() {
  using Holds = AtomicFileSetError::Holds;
  // Places 0 .. files_.size() - 1 get the new members; the rest (left_out_) lose their file.
  const std::size_t places = files_.size() + left_out_.size();
  const auto discard_all = [&] {
    for (auto& f : files_) f->discard();
  };
  // 1. Every member whole and synced under its temporary name.
  const Holds untouched = untouched_holds();
  for (auto& f : files_) {
    try {
      f->finish();
    } catch (const std::system_error& e) {
      discard_all();
      throw AtomicFileSetError(e.code(), e.what(), untouched);
    }
  }
  // 2. The previous files set aside under unique names; hard links keep them visible
  //    under their own names meanwhile (rename where the file system has no links).
  std::vector<std::string> backups(places);
  const auto drop_backups = [&] {
    for (const std::string& b : backups)
      if (!b.empty()) ::unlink(b.c_str());  // a stray backup is harmless: not checked
  };
  for (std::size_t i = 0; i < places; ++i) {
    const std::string& dest = destination(i);
    struct stat st {};
    if (::lstat(dest.c_str(), &st) != 0) {
      if (errno == ENOENT) continue;
      const int error = errno;
      discard_all();
      drop_backups();
      throw AtomicFileSetError(std::error_code(error, std::generic_category()),
                               fmt::format("{}: cannot stat", dest), untouched);
    }
    if (!S_ISREG(st.st_mode)) continue;  // not a file: its step below fails and undoes the rest
    std::string backup = unique_name_beside(dest, "old");
    if (::link(dest.c_str(), backup.c_str()) != 0) {
      const int error = errno;
      if (error != EPERM && error != EOPNOTSUPP && error != EMLINK) {
        discard_all();
        drop_backups();
        throw AtomicFileSetError(std::error_code(error, std::generic_category()),
                                 fmt::format("cannot link {} to {}", dest, backup), untouched);
      }
      if (::rename(dest.c_str(), backup.c_str()) != 0) {
        const int error2 = errno;
        discard_all();
        // Put back what was moved aside so far.
        bool restored = true;
        for (std::size_t k = 0; k < i; ++k)
          if (!backups[k].empty() && ::link(backups[k].c_str(), destination(k).c_str()) != 0 && errno != EEXIST)
            restored = false;
        drop_backups();
        throw AtomicFileSetError(std::error_code(error2, std::generic_category()),
                                 fmt::format("cannot rename {} to {}", dest, backup),
                                 restored ? untouched : Holds::mixed);
      }
    }
    backups[i] = std::move(backup);
  }
  // 3. The new files into place and the left-out ones removed; a failure takes back what
  //    was done.
  for (std::size_t i = 0; i < places; ++i) {
    const std::string& dest = destination(i);
    std::string what;
    if (i < files_.size()) {
      if (::rename(files_[i]->temp_path().c_str(), dest.c_str()) == 0) continue;
      what = fmt::format("cannot rename {} to {}", files_[i]->temp_path(), dest);
    } else {
      if (::unlink(dest.c_str()) == 0 || errno == ENOENT) continue;
      what = fmt::format("cannot remove {}", dest);
    }
    const int error = errno;
    bool restored = true;
    for (std::size_t k = 0; k < places; ++k) {
      const std::string& back = destination(k);
      if (k < i) {  // done: a new file goes, the previous one comes back
        if (backups[k].empty()) {
          if (k < files_.size() && ::unlink(back.c_str()) != 0) restored = false;
        } else if (::rename(backups[k].c_str(), back.c_str()) == 0) {
          backups[k].clear();
        } else {
          restored = false;
          backups[k].clear();  // kept: the only copy of the previous file
        }
      } else if (!backups[k].empty()) {  // not done: where rename was used, move it back
        struct stat st {};
        if (::lstat(back.c_str(), &st) != 0 && ::rename(backups[k].c_str(), back.c_str()) != 0) restored = false;
      }
    }
    discard_all();
    drop_backups();
    throw AtomicFileSetError(std::error_code(error, std::generic_category()), what,
                             restored ? untouched : Holds::mixed);
  }
  for (auto& f : files_) f->committed_ = true;
  drop_backups();
}

}  // namespace hil::can
