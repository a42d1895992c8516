#include "can/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "can/candump.hpp"
#include "can/file_io.hpp"
#include "can/file_syncer.hpp"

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
  /// For each name, a scenario's set as the bench stages it: its folder scenarios/NAME
  /// made, trace.log written "new NAME", prepared, then absorbed into `run` (which leaves
  /// the scenario's set empty).
  void absorb_scenarios(AtomicFileSet& run, std::initializer_list<const char*> names) const {
    for (const char* name : names) {
      AtomicFileSet scenario;
      scenario.make_folders((dir / "scenarios" / name).string());
      scenario.add((dir / "scenarios" / name / "trace.log").string()).write(std::string("new ") + name);
      scenario.prepare();
      run.absorb(scenario);
      EXPECT_EQ(scenario.size(), 0U);
    }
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


// Every regular file under `root`, by path relative to it, with its content.
std::map<std::string, std::string> tree(const fs::path& root) {
  std::map<std::string, std::string> files;
  if (!fs::exists(root)) return files;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = read(e.path());
  }
  return files;
}

std::size_t open_descriptors() {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator("/proc/self/fd"), fs::directory_iterator()));
}

// One set across folders (a whole run: the campaign's files and every scenario folder),
// made of sets prepared apart and joined: after a failure every folder holds its previous
// files, and the folders the set made are gone.
TEST_F(AtomicFileTest, FileSetAcrossFoldersFailsWholeAndRemovesTheFoldersItMade) {
  fs::create_directories(dir / "scenarios" / "a");
  write_file_atomically((dir / "scenarios" / "a" / "trace.log").string(), "old a");
  write_file_atomically((dir / "summary.json").string(), "old summary");
  fs::create_directory(dir / "report.html");  // the campaign's last member cannot be placed
  const auto before = tree(dir);
  AtomicFileSet run;
  absorb_scenarios(run, {"a", "b"});
  EXPECT_TRUE(fs::is_directory(dir / "scenarios" / "b"));  // made, empty but for a temporary
  run.add((dir / "summary.json").string()).write("new summary");
  run.add((dir / "report.html").string()).write("new page");
  const auto e = commit_fails(run);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  EXPECT_EQ(e->code().value(), EISDIR) << e->what();
  EXPECT_EQ(e->holds_text("run", "out"), "out holds the previous run");
  EXPECT_EQ(tree(dir), before);  // byte for byte, and no temporary or backup
  EXPECT_FALSE(fs::exists(dir / "scenarios" / "b"));  // the folder the set made is gone
  EXPECT_TRUE(fs::is_directory(dir / "scenarios" / "a"));
}

TEST_F(AtomicFileTest, FileSetAcrossFoldersCommitsEveryFolder) {
  fs::create_directories(dir / "scenarios" / "a");
  write_file_atomically((dir / "scenarios" / "a" / "trace.log").string(), "old a");
  write_file_atomically((dir / "summary.json").string(), "old summary");
  AtomicFileSet run;
  absorb_scenarios(run, {"a", "b"});
  run.add((dir / "summary.json").string()).write("new summary");
  run.commit();
  const std::map<std::string, std::string> want{
      {"scenarios/a/trace.log", "new a"}, {"scenarios/b/trace.log", "new b"}, {"summary.json", "new summary"}};
  EXPECT_EQ(tree(dir), want);
  EXPECT_EQ(run.size(), 0U);  // spent; the folders it made stay with their files
}

TEST_F(AtomicFileTest, FirstSetAcrossFoldersLeavesNoFolderAfterAFailure) {
  fs::create_directory(dir / "junit.xml");
  {
    AtomicFileSet run;
    run.make_folders((dir / "scenarios" / "a").string());
    run.add((dir / "scenarios" / "a" / "trace.log").string()).write("new");
    run.add((dir / "junit.xml").string()).write("new");
    try {
      run.commit();
      FAIL() << "expected an error";
    } catch (const AtomicFileSetError& e) {
      EXPECT_EQ(e.holds(), AtomicFileSetError::Holds::none);
      EXPECT_EQ(e.holds_text("run", "out"), "out holds no run (there was none before)");
    }
  }
  EXPECT_FALSE(fs::exists(dir / "scenarios"));
  EXPECT_EQ(entries(), 1U);  // only the directory that was in the way
  // A set that ends without a commit removes its folders too.
  {
    AtomicFileSet unused;
    unused.make_folders((dir / "scenarios" / "b").string());
    unused.add((dir / "scenarios" / "b" / "trace.log").string()).write("new");
  }
  EXPECT_FALSE(fs::exists(dir / "scenarios"));
}

// Sets made on several threads: the one that made the parent folder may be absorbed after
// one that only made a child in it; a failure still removes all of them, children first.
TEST_F(AtomicFileTest, FoldersOfAbsorbedSetsAreRemovedChildrenFirst) {
  AtomicFileSet b;  // makes scenarios/ and scenarios/b
  b.make_folders((dir / "scenarios" / "b").string());
  AtomicFileSet a;  // finds scenarios/ made, makes scenarios/a
  a.make_folders((dir / "scenarios" / "a").string());
  AtomicFileSet run;
  run.absorb(a);
  run.absorb(b);
  run.discard();
  EXPECT_FALSE(fs::exists(dir / "scenarios"));
  EXPECT_EQ(entries(), 0U);
}

TEST_F(AtomicFileTest, MakeFoldersRefusesAFileInTheWay) {
  write_file_atomically((dir / "scenarios").string(), "a file");
  AtomicFileSet set;
  try {
    set.make_folders((dir / "scenarios" / "a").string());
    FAIL() << "expected an error";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), ENOTDIR);
    EXPECT_NE(std::string(e.what()).find((dir / "scenarios").string() + ": cannot create the folder"), std::string::npos)
        << e.what();
  }
}

// A prepared set keeps its members on disk, closed: a run of thousands of files holds no
// descriptor for them.
TEST_F(AtomicFileTest, PreparedSetHoldsNoDescriptor) {
  const std::size_t before = open_descriptors();
  AtomicFileSet run;
  for (int i = 0; i < 200; ++i) {
    AtomicFileSet scenario;
    scenario.add((dir / ("f" + std::to_string(i))).string()).write("x");
    scenario.prepare();
    run.absorb(scenario);
  }
  EXPECT_EQ(open_descriptors(), before);
  EXPECT_EQ(read(run.current_path((dir / "f7").string())), "x");  // the staged content, by its temporary
  EXPECT_EQ(run.current_path((dir / "other").string()), (dir / "other").string());
  run.commit();
  EXPECT_EQ(entries(), 200U);
}

// The rename phase, once every temporary is written: a rename that fails half way (EIO)
// takes back the ones done; the folder holds the previous set.
struct FailingRenames {
  int fail_at = -1;          // the rename (0-based, counting from the first) that fails
  std::string fail_from;     // or: every rename whose source contains this
  int calls = 0;
  AtomicFileSetCalls calls_for_set() {
    AtomicFileSetCalls c = AtomicFileSetCalls::system();
    c.rename = [this](const char* from, const char* to) {
      const int n = calls++;
      if (n == fail_at || (!fail_from.empty() && std::string(from).find(fail_from) != std::string::npos)) {
        errno = EIO;
        return -1;
      }
      return ::rename(from, to);
    };
    return c;
  }
};

TEST_F(AtomicFileTest, RenamePhaseFailingHalfWayIsUndone) {
  for (const char* name : {"a", "b", "c", "d"}) write_file_atomically((dir / name).string(), std::string("old ") + name);
  const auto before = tree(dir);
  FailingRenames seam;
  seam.fail_at = 2;  // a and b are in place when c fails
  AtomicFileSet set;
  set.set_calls(seam.calls_for_set());
  for (const char* name : {"a", "b", "c", "d"}) set.add((dir / name).string()).write(std::string("new ") + name);
  try {
    set.commit();
    FAIL() << "expected an error";
  } catch (const AtomicFileSetError& e) {
    EXPECT_EQ(e.holds(), AtomicFileSetError::Holds::previous);
    EXPECT_EQ(e.code().value(), EIO);
    EXPECT_NE(std::string(e.what()).find("to " + (dir / "c").string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(seam.calls, 5);  // a, b, c (failed), then b and a taken back
  EXPECT_EQ(tree(dir), before);
  // ... and without the failure the same set goes in whole (the check above can fail).
  AtomicFileSet again;
  for (const char* name : {"a", "b", "c", "d"}) again.add((dir / name).string()).write(std::string("new ") + name);
  again.commit();
  EXPECT_EQ(read(dir / "a"), "new a");
  EXPECT_EQ(read(dir / "d"), "new d");
  EXPECT_EQ(entries(), 4U);
}

// When taking back fails too, the error says exactly which file holds what.
TEST_F(AtomicFileTest, RollbackThatFailsSaysWhichFileHoldsWhat) {
  for (const char* name : {"a", "b"}) write_file_atomically((dir / name).string(), std::string("old ") + name);
  FailingRenames seam;
  seam.fail_at = 2;           // c fails after a and b are in place
  seam.fail_from = "/a.old.";  // and a's previous file cannot be renamed back
  AtomicFileSet set;
  set.set_calls(seam.calls_for_set());
  for (const char* name : {"a", "b", "c"}) set.add((dir / name).string()).write(std::string("new ") + name);
  std::string mix;
  try {
    set.commit();
    FAIL() << "expected an error";
  } catch (const AtomicFileSetError& e) {
    EXPECT_EQ(e.holds(), AtomicFileSetError::Holds::mixed);
    mix = e.mix();
    EXPECT_EQ(e.holds_text("run", "out"), "out holds a mix of the previous and the new run: " + mix);
  }
  const std::string kept_prefix = (dir / "a").string() + ".old.";
  EXPECT_EQ(mix.rfind((dir / "a").string() + " holds the new file; the previous one is kept as " + kept_prefix, 0), 0U)
      << mix;
  EXPECT_EQ(mix.find((dir / "b").string()), std::string::npos) << mix;  // b is back
  const std::string kept = mix.substr(mix.find(kept_prefix));
  EXPECT_EQ(read(kept), "old a");
  EXPECT_EQ(read(dir / "a"), "new a");
  EXPECT_EQ(read(dir / "b"), "old b");
  EXPECT_FALSE(fs::exists(dir / "c"));
  EXPECT_EQ(entries(), 3U);  // a, b and a's previous file; no temporary
}

// A folder at a place is refused before anything is renamed.
TEST_F(AtomicFileTest, FolderInTheWayIsRefusedBeforeAnyRename) {
  write_file_atomically((dir / "a").string(), "old");
  fs::create_directory(dir / "z");
  FailingRenames seam;  // counts, fails nothing
  AtomicFileSet set;
  set.set_calls(seam.calls_for_set());
  set.add((dir / "a").string()).write("new");
  set.add((dir / "z").string()).write("new");
  EXPECT_THROW(set.commit(), AtomicFileSetError);
  EXPECT_EQ(seam.calls, 0);
  EXPECT_EQ(read(dir / "a"), "old");
  EXPECT_EQ(entries(), 2U);
}

// With a syncer the members are synced on its thread, and commit renames none of them
// before every sync handed over is done, members of absorbed sets too: the order on disk
// is that of syncs in line.
TEST_F(AtomicFileTest, FileSetWithASyncerRenamesOnlyAfterEveryMemberIsSynced) {
  previous({"a", "summary"});
  std::mutex mu;
  std::set<std::string> synced;  // files whose fsync has returned
  FileSyncer syncer([&](int fd) {
    const std::string path = fs::read_symlink("/proc/self/fd/" + std::to_string(fd)).string();
    const int r = ::fsync(fd);  // a real one: it takes the disk's time
    std::lock_guard lock(mu);
    synced.insert(path);
    return r;
  });
  std::vector<std::string> renamed_unsynced;
  int renames = 0;
  AtomicFileSet run;
  run.set_syncer(&syncer);
  AtomicFileSetCalls calls = AtomicFileSetCalls::system();
  calls.rename = [&](const char* from, const char* to) {
    ++renames;
    std::lock_guard lock(mu);
    if (synced.count(from) == 0) renamed_unsynced.push_back(from);
    return ::rename(from, to);
  };
  run.set_calls(calls);
  for (const char* name : {"a", "b"}) {
    AtomicFileSet scenario;
    scenario.set_syncer(&syncer);
    scenario.add(at(name)).write(std::string(1 << 20, 'n'));  // 1 MiB each
    scenario.prepare();
    run.absorb(scenario);
  }
  AtomicFile& summary = run.add(at("summary"));
  summary.write("new summary");
  summary.finish(&syncer);  // finished early, as the campaign's reports are
  run.add(at("junit")).write("new junit");
  run.commit();
  EXPECT_EQ(renames, 4);
  EXPECT_EQ(synced.size(), 4U);
  EXPECT_TRUE(renamed_unsynced.empty()) << renamed_unsynced.front();
  EXPECT_EQ(text("summary"), "new summary");
  EXPECT_EQ(text("a"), std::string(1 << 20, 'n'));
  EXPECT_EQ(entries(), 4U);  // no temporary, no backup
}

// A sync that fails on the syncer's thread fails the commit like a failed write: nothing
// is put in place, no temporary is left, and the error names the file and errno.
TEST_F(AtomicFileTest, FileSetWhoseSyncFailsKeepsThePreviousSet) {
  previous({"a", "b"});
  const auto before = tree(dir);
  FileSyncer syncer([&](int fd) {
    const std::string path = fs::read_symlink("/proc/self/fd/" + std::to_string(fd)).string();
    if (path.rfind(at("b") + ".tmp.", 0) == 0) {
      errno = EIO;
      return -1;
    }
    return ::fsync(fd);
  });
  AtomicFileSet set;
  set.set_syncer(&syncer);
  add_new(set, {"a", "b", "c"});
  const std::optional<AtomicFileSetError> e = commit_fails(set);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->code().value(), EIO);
  EXPECT_EQ(e->holds(), AtomicFileSetError::Holds::previous);
  const std::string what = e->what();
  EXPECT_EQ(what.rfind(at("b") + ".tmp.", 0), 0U) << what;
  EXPECT_NE(what.find(": fsync"), std::string::npos) << what;
  EXPECT_EQ(tree(dir), before);  // a and b old, c absent, no temporary
}

TEST_F(AtomicFileTest, SamePlaceTwiceInOneSetIsRefused) {
  AtomicFileSet a, b;
  a.add((dir / "x").string()).write("1");
  b.add((dir / "x").string()).write("2");
  EXPECT_THROW(a.absorb(b), std::invalid_argument);
  EXPECT_THROW(a.add((dir / "x").string()), std::invalid_argument);
}

}  // namespace
}  // namespace hil::can
