#include "can/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "can/candump.hpp"
#include "can/file_io.hpp"

namespace hil::can {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every call of umask(2) in this executable comes here (the definition interposes libc's
// for the code linked in) and is counted, then made. umask is process-wide: the product
// must never call it while threads may be creating files.
std::atomic<int> g_umask_calls{0};

}  // namespace
}  // namespace hil::can

extern "C" mode_t umask(mode_t mask) noexcept {
  ++hil::can::g_umask_calls;
  return static_cast<mode_t>(::syscall(SYS_umask, mask));
}

namespace hil::can {
namespace {

std::string fmt_name(int thread, int i) { return "t" + std::to_string(thread) + "-" + std::to_string(i); }

struct AtomicFileTest : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("agv-atomic-" + std::to_string(::getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
  }
  /// The path of `name` in the test's folder.
  std::string at(const char* name) const { return (dir / name).string(); }
  /// A previous set: each file written whole with "old".
  void previous(std::initializer_list<const char*> names) const {
    for (const char* name : names) write_file_atomically(at(name), "old");
  }
  /// Members of `set`, each written "new".
  void add_new(AtomicFileSet& set, std::initializer_list<const char*> names) const {
    for (const char* name : names) set.add(at(name)).write("new");
  }
  /// The content of `name` in the test's folder.
  std::string text(const char* name) const { return read(dir / name); }
  /// Commits a set that must fail; returns the error (a test failure when it did not).
  static std::optional<AtomicFileSetError> commit_fails(AtomicFileSet& set) {
    try {
      set.commit();
    } catch (const AtomicFileSetError& e) {
      return e;
    }
    ADD_FAILURE() << "expected the commit to fail";
    return std::nullopt;
  }
};

TEST_F(AtomicFileTest, UncommittedWriteLeavesThePreviousFileAndNoTemporary) {
  const auto target = dir / "report.json";
  write_file_atomically(target, "old");
  {
    AtomicFile f(target);
    f.write("new but unfinished");
    EXPECT_EQ(read(target), "old");  // nothing visible before commit
    EXPECT_EQ(entries(), 2U);        // the report and the temporary
  }
  EXPECT_EQ(read(target), "old");
  EXPECT_EQ(entries(), 1U);
}

TEST_F(AtomicFileTest, CommitReplacesWhole) {
  const auto target = dir / "junit.xml";
  write_file_atomically(target, "old");
  AtomicFile f(target);
  f.write("first ");
  std::fputs("second", f.stream());
  f.commit();
  EXPECT_EQ(read(target), "first second");
  EXPECT_EQ(entries(), 1U);
  // As readable as any file the user creates (not mkstemp's 0600).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  EXPECT_EQ(static_cast<unsigned>(fs::status(target).permissions()) & 0777U, 0666U & ~mask);
}

TEST_F(AtomicFileTest, MissingFolderIsAnErrorNamingThePath) {
  try {
    AtomicFile f(dir / "no" / "such" / "report.json");
    FAIL() << "expected an error";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), ENOENT);
    EXPECT_NE(std::string(e.what()).find("report.json"), std::string::npos);
  }
}


// Every output file gets the mode the umask gives, also when many threads create files
// at once (umask(2) is process-wide: a thread that changes it, even briefly, changes the
// mode of the files other threads create meanwhile).
void expect_modes_under_umask(const fs::path& dir, mode_t mask, unsigned expected) {
  const mode_t saved = ::umask(mask);
  const int calls_before = g_umask_calls.load();
  constexpr int kThreads = 4, kFiles = 60, kTemporaries = 2000;
  std::atomic<int> wrong_temporaries{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&dir, &wrong_temporaries, t, expected] {
      // Temporaries as fast as they can be made (no fsync), checked while open.
      for (int i = 0; i < kTemporaries; ++i) {
        AtomicFile f((dir / ("scratch-" + std::to_string(t))).string());
        struct stat st {};
        if (::fstat(::fileno(f.stream()), &st) != 0 || (st.st_mode & 0777U) != expected) ++wrong_temporaries;
      }
      for (int i = 0; i < kFiles; ++i) {
        const std::string stem = (dir / fmt_name(t, i)).string();
        write_file_atomically(stem + ".json", "{}");
        CandumpWriter log(stem + ".log");
        log.commit();
        OutputFile out(stem + ".pcapng");
        out.write("x", 1);
        out.commit();
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(g_umask_calls.load(), calls_before) << "umask() called while files were created";
  EXPECT_EQ(wrong_temporaries.load(), 0);
  EXPECT_EQ(::umask(saved), mask) << "the process umask changed";
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(static_cast<unsigned>(e.status().permissions()) & 0777U, expected) << e.path();
  }
  EXPECT_EQ(files, static_cast<std::size_t>(kThreads * kFiles * 3));
}

TEST_F(AtomicFileTest, ModeIsTheUmasksFromManyThreads022) { expect_modes_under_umask(dir, 022, 0644U); }
TEST_F(AtomicFileTest, ModeIsTheUmasksFromManyThreads077) { expect_modes_under_umask(dir, 077, 0600U); }

TEST_F(AtomicFileTest, TemporaryNamesAreUniqueAndExclusive) {
  const std::string target = at("telemetry.lcmlog");
  TemporaryFile a = create_temporary_beside(target);
  TemporaryFile b = create_temporary_beside(target);
  EXPECT_NE(a.path, b.path);
  EXPECT_EQ(a.path.rfind(target + ".tmp." + std::to_string(::getpid()) + ".", 0), 0U) << a.path;
  ::close(a.fd);
  ::close(b.fd);
}

// A report set: all members replaced together, or none.
TEST_F(AtomicFileTest, FileSetCommitReplacesEveryMember) {
  write_file_atomically(at("report.json"), "old json");
  AtomicFileSet set;
  set.add(at("report.json")).write("new json");
  set.add(at("junit.xml")).write("new junit");
  EXPECT_EQ(entries(), 3U);  // the previous report and two temporaries
  set.commit();
  EXPECT_EQ(text("report.json"), "new json");
  EXPECT_EQ(text("junit.xml"), "new junit");
  EXPECT_EQ(entries(), 2U);  // no temporary, no backup
}

TEST_F(AtomicFileTest, FileSetFailureKeepsThePreviousSetWhole) {
  previous({"report.json", "junit.xml"});
  fs::create_directory(dir / "report.html");  // the last member cannot be renamed into place
  AtomicFileSet set;
  add_new(set, {"report.json", "junit.xml", "report.html"});
  const auto e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  EXPECT_NE(std::string(e->what()).find("report.html"), std::string::npos) << e->what();
  EXPECT_EQ(e->code().value(), EISDIR) << e->what();
  EXPECT_EQ(e->holds_text(), "the folder holds the previous report set");
  EXPECT_EQ(text("report.json"), "old");
  EXPECT_EQ(text("junit.xml"), "old");
  EXPECT_TRUE(fs::is_directory(dir / "report.html"));
  EXPECT_EQ(entries(), 3U);  // no temporary, no backup
}

TEST_F(AtomicFileTest, FileSetFailureWithoutPreviousSetLeavesNothing) {
  fs::create_directory(dir / "junit.xml");
  AtomicFileSet set;
  add_new(set, {"report.json", "junit.xml"});
  const auto e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::none);
  EXPECT_FALSE(fs::exists(dir / "report.json"));
  EXPECT_EQ(entries(), 1U);  // only the directory that was in the way
}

// A file the new set does not have goes with the commit, and comes back after a failure.
TEST_F(AtomicFileTest, FileSetCommitRemovesALeftOutFile) {
  previous({"trace.log", "requirements.yaml"});
  AtomicFileSet set;
  add_new(set, {"trace.log"});
  set.leave_out(at("requirements.yaml"));
  set.leave_out(at("never-there.yaml"));  // nothing there: fine
  set.commit();
  EXPECT_EQ(text("trace.log"), "new");
  EXPECT_FALSE(fs::exists(dir / "requirements.yaml"));
  EXPECT_EQ(entries(), 1U);  // no temporary, no backup
}

TEST_F(AtomicFileTest, FileSetFailureBringsALeftOutFileBack) {
  previous({"trace.log", "requirements.yaml"});
  fs::create_directory(dir / "trace.pcapng");  // a member after the left-out one cannot be placed
  AtomicFileSet set;
  add_new(set, {"trace.log"});
  set.leave_out(at("requirements.yaml"));
  set.add(at("trace.pcapng")).write("new");
  const auto e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  EXPECT_EQ(e->code().value(), EISDIR) << e->what();
  EXPECT_EQ(e->holds_text("scenario set", "scenarios/drive"), "scenarios/drive holds the previous scenario set");
  EXPECT_EQ(text("trace.log"), "old");
  EXPECT_EQ(text("requirements.yaml"), "old");
  EXPECT_EQ(entries(), 3U);  // no temporary, no backup
}

TEST_F(AtomicFileTest, FileSetLeftOutPlaceInTheWayUndoesTheMembers) {
  previous({"trace.log"});
  fs::create_directories(dir / "requirements.yaml" / "inside");  // cannot be removed
  AtomicFileSet set;
  add_new(set, {"trace.log"});
  set.leave_out(at("requirements.yaml"));
  const auto e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  EXPECT_NE(std::string(e->what()).find("cannot remove " + at("requirements.yaml")), std::string::npos) << e->what();
  EXPECT_EQ(text("trace.log"), "old");
  EXPECT_TRUE(fs::is_directory(dir / "requirements.yaml" / "inside"));
  EXPECT_EQ(entries(), 2U);
}

TEST_F(AtomicFileTest, FileSetWhosePreviousSetIsOnlyALeftOutFileHoldsIt) {
  previous({"requirements.yaml"});
  fs::create_directory(dir / "trace.log");
  AtomicFileSet set;
  add_new(set, {"trace.log"});
  set.leave_out(at("requirements.yaml"));
  const auto e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  EXPECT_EQ(text("requirements.yaml"), "old");
}

}  // namespace
}  // namespace hil::can
