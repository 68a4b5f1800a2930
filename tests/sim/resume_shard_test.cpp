// Crash safety, resume and sharding of `lfsim simulate` / `lfsim merge`
// (sim/simulate.h), through the command line: the finished dataset must be
// byte-identical (every file but log.json) to an uninterrupted run, whether the
// run was killed at any fault point (LFSIM_FAULT_AT, core/fault.h) or at a
// random moment (SIGKILL), split into shards and merged, or run with another
// thread count. Tiny rigs keep every run well under a second of rendering.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "lfsim/core/json.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace {

namespace fs = std::filesystem;
using lfsim::Json;
using lfsim::test::read_text;

void spit(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

// ---- running lfsim (tests/common/run_lfsim.h) ------------------------------------

using Result = lfsim::test::LfsimRun;
using lfsim::test::LfsimProcess;

fs::path g_log_dir;  // set by the fixture: stdout.txt and stderr.txt of the last run

// `lfsim ARGS` to the end, with `env` added to the environment (from which
// run_lfsim removes every LFSIM_FAULT_* variable, so that only the test decides).
Result run(const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
  return lfsim::test::run_lfsim(args, g_log_dir, env);
}

std::string command(const std::vector<std::string>& args) {
  std::string s = "lfsim";
  for (const auto& a : args) s += " " + a;
  return s;
}

// ---- dataset folders -----------------------------------------------------------

// The temporary names of atomic writers (".<name>.tmp<pid>[.ext]"), as simulate
// cleans them up.
bool is_temporary(const fs::path& p) {
  static const std::regex tmp(R"(^\..+\.tmp[0-9]+(\.[a-z]+)?$)");
  return std::regex_match(p.filename().string(), tmp);
}

using Snapshot = std::map<std::string, std::string>;

// An EXR with its capDate attribute (the write time OpenImageIO stamps unless
// the writer sets DateTime) blanked: to say why two EXRs differ.
std::string without_capdate(std::string b) {
  static const std::string key("capDate\0string\0", 15);
  const auto at = b.find(key);
  if (at == std::string::npos || at + key.size() + 4 > b.size()) return b;
  std::uint32_t n = 0;
  std::memcpy(&n, b.data() + at + key.size(), 4);  // little-endian size, then the value
  const std::size_t from = at + key.size() + 4;
  if (from + n <= b.size()) b.replace(from, n, n, '0');
  return b;
}

// Every entry below `dir` (relative path -> bytes; folders as "name/" -> "").
// Hidden files and folders are included: a leftover must show up.
Snapshot snapshot(const fs::path& dir, bool with_log) {
  Snapshot files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).generic_string();
    if (!with_log && rel == "log.json") continue;
    if (e.is_directory()) files[rel + "/"] = "";
    else files[rel] = read_text(e.path());
  }
  return files;
}

// Equality of two snapshots, naming missing, extra and differing files.
testing::AssertionResult same_snapshot(const Snapshot& fa, const Snapshot& fb) {
  std::string missing, extra, differ;
  for (const auto& [k, v] : fa) {
    const auto it = fb.find(k);
    if (it == fb.end()) missing += " " + k;
    else if (it->second != v) {
      differ += " " + k;
      if (k.size() > 4 && k.compare(k.size() - 4, 4, ".exr") == 0 && without_capdate(v) == without_capdate(it->second))
        differ += " (only its capDate timestamp)";
    }
  }
  for (const auto& [k, v] : fb)
    if (!fa.count(k)) extra += " " + k;
  if (missing.empty() && extra.empty() && differ.empty()) return testing::AssertionSuccess();
  auto f = testing::AssertionFailure();
  if (!missing.empty()) f << "\n  missing:" << missing;
  if (!extra.empty()) f << "\n  extra:" << extra;
  if (!differ.empty()) f << "\n  different bytes:" << differ;
  return f;
}

// Byte-for-byte equality of two folders (log.json aside unless with_log).
testing::AssertionResult same_files(const fs::path& a, const fs::path& b, bool with_log = false) {
  if (!fs::is_directory(a) || !fs::is_directory(b))
    return testing::AssertionFailure() << a << " or " << b << " is no folder";
  const auto r = same_snapshot(snapshot(a, with_log), snapshot(b, with_log));
  if (r) return r;
  return testing::AssertionFailure() << b << " differs from " << a << ":" << r.message();
}

bool complete_png(const std::string& b) {
  static const std::string sig("\x89PNG\r\n\x1a\n", 8);
  static const std::string iend("\0\0\0\0IEND\xae\x42\x60\x82", 12);
  return b.size() > sig.size() + iend.size() && b.compare(0, sig.size(), sig) == 0 &&
         b.compare(b.size() - iend.size(), iend.size(), iend) == 0;
}

bool exr_header(const std::string& b) { return b.size() > 8 && b.compare(0, 4, std::string("\x76\x2f\x31\x01", 4)) == 0; }

// What a killed run may leave: no file under its real name is truncated (the
// renames are atomic), and a dataset.json lists only complete images.
testing::AssertionResult consistent(const fs::path& out) {
  if (!fs::exists(out)) return testing::AssertionSuccess();
  std::string bad;
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    if (!e.is_regular_file() || is_temporary(e.path())) continue;
    const std::string rel = fs::relative(e.path(), out).generic_string();
    const std::string bytes = read_text(e.path());
    const std::string ext = e.path().extension().string();
    if (ext == ".png" && !complete_png(bytes)) bad += "\n  truncated PNG: " + rel;
    if (ext == ".exr" && !exr_header(bytes)) bad += "\n  not an EXR: " + rel;
    if (ext == ".json" && !Json::accept(bytes)) bad += "\n  truncated JSON: " + rel;
  }
  if (fs::exists(out / "dataset.json")) {
    try {
      const Json d = Json::parse(read_text(out / "dataset.json"));
      for (const auto& v : d.at("views")) {
        const fs::path img = out / v.at("image").get<std::string>();
        if (!fs::exists(img) || !complete_png(read_text(img)))
          bad += "\n  dataset.json lists a missing or partial image: " + v.at("image").get<std::string>();
      }
    } catch (const std::exception& ex) {
      bad += std::string("\n  dataset.json: ") + ex.what();
    }
  }
  if (bad.empty()) return testing::AssertionSuccess();
  return testing::AssertionFailure() << out << ":" << bad;
}

// View log entries a killed run left (views that count as done). Also
// polled while a run is under way: a folder that vanishes meanwhile (a run
// finishing removes it) counts what was read so far, without throwing.
int views_done(const fs::path& out) {
  const fs::path dir = out / ".lfsim-partial" / "log";
  std::error_code ec;
  int n = 0;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec) && !is_temporary(it->path()) && it->path().extension() == ".json") ++n;
  return n;
}

// "(… in this shard, K already done)" and "N views rendered" on stderr
// (-1 when absent).
int already_done(const std::string& err) {
  std::smatch m;
  static const std::regex re(R"(in this shard, ([0-9]+) already done\))");
  return std::regex_search(err, m, re) ? std::stoi(m[1]) : -1;
}
int views_rendered(const std::string& err) {
  std::smatch m;
  static const std::regex re(R"(: ([0-9]+) views rendered in )");
  return std::regex_search(err, m, re) ? std::stoi(m[1]) : -1;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ---- rigs ----------------------------------------------------------------------

std::string rig_yaml(int rows, int columns, int width, int height, double f, int spp, int seed) {
  std::ostringstream y;
  y << "# resume test rig: " << rows << "x" << columns << " grid in the tag room\n"
    << "scene: tagroom\n"
    << "camera: {width: " << width << ", height: " << height << ", fx: " << f << ", fy: " << f
    << ", dist: [-0.05, 0.01, 0, 0, 0]}\n"
    << "render: {spp: " << spp << ", integrator: direct, seed: " << seed << "}\n"
    << "path:\n"
    << "  type: grid\n"
    << "  rows: " << rows << "\n"
    << "  columns: " << columns << "\n"
    << "  spacing: 0.1\n"
    << "  centre: [0, 1.45, 1.35]\n"
    << "  target: [0, 0.95, -0.6]\n"
    << "  up: [0, 1, 0]\n"
    << "aov: true\n"
    << "exports: [colmap, tum]\n";
  return y.str();
}

constexpr int kViews = 6;       // the small rig: 2x3
constexpr int kKillViews = 9;   // the kill-loop rig: 3x3

class ResumeShard : public testing::Test {
 protected:
  static std::unique_ptr<lfsim::test::ScratchDir> scratch_;
  static fs::path root_, rig_, rig_other_, rig_kill_, ref_;

  static void SetUpTestSuite() {
    scratch_ = std::make_unique<lfsim::test::ScratchDir>("resume_shard");
    root_ = scratch_->path();
    g_log_dir = root_ / "logs";
    rig_ = root_ / "rig.yaml";
    rig_other_ = root_ / "rig-seed6.yaml";
    rig_kill_ = root_ / "rig-kill.yaml";
    spit(rig_, rig_yaml(2, 3, 96, 72, 70, 2, 5));
    spit(rig_other_, rig_yaml(2, 3, 96, 72, 70, 2, 6));
    spit(rig_kill_, rig_yaml(3, 3, 160, 120, 116, 4, 5));
  }
  static void TearDownTestSuite() { scratch_.reset(); }  // kept for inspection when a test failed

  static fs::path dir(const std::string& name) {
    const fs::path p = root_ / name;
    fs::remove_all(p);
    return p;
  }

  static std::vector<std::string> simulate_args(const fs::path& rig, const fs::path& out, bool quiet = true) {
    std::vector<std::string> a = {"simulate", rig.string(), "-o", out.string()};
    if (quiet) a.push_back("-q");
    return a;
  }

  // The uninterrupted run of the small rig, made once.
  static const fs::path& reference() {
    if (ref_.empty()) {
      const fs::path out = dir("ref");
      const auto t0 = std::chrono::steady_clock::now();
      const Result r = run(simulate_args(rig_, out));
      std::printf("reference: %.2f s\n", seconds_since(t0));
      EXPECT_EQ(r.exit_code, 0) << r.err;
      ref_ = out;
    }
    return ref_;
  }
};
std::unique_ptr<lfsim::test::ScratchDir> ResumeShard::scratch_;
fs::path ResumeShard::root_, ResumeShard::rig_, ResumeShard::rig_other_, ResumeShard::rig_kill_,
    ResumeShard::ref_;

// 1. The reference holds exactly the dataset's files: nothing hidden is left.
TEST_F(ResumeShard, ReferenceHoldsExactlyTheDataset) {
  const fs::path& ref = reference();
  std::set<std::string> files;
  for (const auto& [k, v] : snapshot(ref, true)) files.insert(k);
  std::set<std::string> expected = {"dataset.json", "truth.json", "log.json", "images/", "aov/"};
  for (int i = 0; i < kViews; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%03d", i);
    expected.insert("images/" + std::string(name) + ".png");
    expected.insert("aov/" + std::string(name) + ".exr");
  }
  // Exports: whatever they write, but only below export/.
  for (const auto& f : files)
    if (f.rfind("export/", 0) == 0) expected.insert(f);
  EXPECT_TRUE(files.count("export/")) << "no exports written";
  std::string diff;
  for (const auto& f : files)
    if (!expected.count(f)) diff += " extra:" + f;
  for (const auto& f : expected)
    if (!files.count(f)) diff += " missing:" + f;
  EXPECT_TRUE(diff.empty()) << diff;
  EXPECT_TRUE(consistent(ref));
  const Json d = Json::parse(read_text(ref / "dataset.json"));
  EXPECT_EQ(d["views"].size(), static_cast<std::size_t>(kViews));
  const Json log = Json::parse(read_text(ref / "log.json"));
  EXPECT_EQ(log["views"].size(), static_cast<std::size_t>(kViews));
}

// 2. A fault at every point, then the same command again: the result equals
// the reference, and the killed folder was consistent. Exhaustive, so about
// 40 s: label `slow` (KillAtRandomMoments covers resuming in the default run).
class ResumeShardSlow : public ResumeShard {};
TEST_F(ResumeShardSlow, FaultInjectionAtEveryPoint) {
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path& ref = reference();

  // Count the points of one uninterrupted run.
  const fs::path traced = dir("fault-trace");
  const Result trace = run(simulate_args(rig_, traced), {"LFSIM_FAULT_TRACE=1"});
  ASSERT_EQ(trace.exit_code, 0) << trace.err;
  EXPECT_TRUE(same_files(ref, traced));
  static const std::regex point(R"(^fault point ([0-9]+): (before|during|after) (.+)$)");
  static const std::regex view_number("view_[0-9]+"), view_index("view_([0-9]+)");
  std::vector<std::string> labels;                       // per point: "stage kind"
  std::vector<int> point_view;                           // per point: the view it writes, or -1
  std::map<std::string, std::map<std::string, int>> stages;  // kind -> stage -> count
  std::istringstream lines(trace.err);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (!std::regex_match(line, m, point)) continue;
    EXPECT_EQ(std::stoul(m[1]), labels.size() + 1) << line;
    const std::string rel =
        std::regex_replace(fs::path(m[3].str()).lexically_relative(traced).generic_string(), view_number, "view_*");
    stages[rel][m[2]]++;
    labels.push_back(m[2].str() + " " + rel);
    std::smatch v;
    const std::string file = m[3].str();
    point_view.push_back(std::regex_search(file, v, view_index) ? std::stoi(v[1]) : -1);
  }
  const int N = static_cast<int>(labels.size());
  ASSERT_GT(N, 0) << "no fault points traced:\n" << trace.err;
  std::printf("%d fault points:\n", N);
  for (const auto& [kind, st] : stages) {
    std::printf("  %-36s", kind.c_str());
    for (const char* s : {"before", "during", "after"}) {
      const auto it = st.find(s);
      std::printf(" %s x%d", s, it == st.end() ? 0 : it->second);
    }
    std::printf("\n");
  }
  for (const char* kind : {"images/view_*.png", "aov/view_*.exr", ".lfsim-partial/log/view_*.json",
                           ".lfsim-partial/state.json", "truth.json", "log.json", "dataset.json"}) {
    ASSERT_TRUE(stages.count(kind)) << "no fault points for " << kind;
    for (const char* s : {"before", "during", "after"}) EXPECT_GT(stages[kind][s], 0) << kind << " " << s;
  }
  bool exports = false;
  for (const auto& [kind, st] : stages) exports = exports || kind.rfind("export/", 0) == 0;
  EXPECT_TRUE(exports) << "no fault points for the exports";

  // Every process start costs ~0.3 s of CPU in dynamic linking alone, so by
  // default the points of the middle views are left out: they repeat those
  // of the first and the last view. LFSIM_TEST_ALL_FAULT_POINTS=1 tests all
  // of them. For the same reason only the killed run is a process (the fault
  // must kill it); the rerun is the library call `lfsim simulate RIG -o OUT`
  // makes (sim::simulate on sim::load_rig(RIG)), in this process, and its
  // report says what it did. (The command line's own resume, messages
  // included, is KillAtRandomMoments'.)
  const bool all = std::getenv("LFSIM_TEST_ALL_FAULT_POINTS") != nullptr;
  ASSERT_EQ(std::getenv("LFSIM_FAULT_AT"), nullptr) << "the reruns run in this process: unset LFSIM_FAULT_AT";
  const lfsim::sim::Rig rig = lfsim::sim::load_rig(rig_.string());
  int tested = 0;
  const fs::path out = root_ / "fault";
  for (int n = 1; n <= N; ++n) {
    const int view = point_view[n - 1];
    if (!all && view > 0 && view < kViews - 1) continue;
    ++tested;
    SCOPED_TRACE("LFSIM_FAULT_AT=" + std::to_string(n) + " (" + labels[n - 1] + ")");
    fs::remove_all(out);
    const Result killed = run(simulate_args(rig_, out), {"LFSIM_FAULT_AT=" + std::to_string(n)});
    ASSERT_EQ(killed.exit_code, 137) << killed.err;
    EXPECT_TRUE(consistent(out));
    const bool was_finished = fs::exists(out / "dataset.json");
    const int done = views_done(out);
    lfsim::sim::SimulateOptions options;
    options.output = out;
    options.quiet = true;
    lfsim::sim::SimulateReport again;
    ASSERT_NO_THROW(again = lfsim::sim::simulate(rig, options));
    EXPECT_TRUE(again.complete);
    EXPECT_EQ(again.views_total, kViews);
    if (was_finished) {
      // Told by the manifest: nothing looked at or rendered.
      EXPECT_EQ(again.views_shard, 0);
      EXPECT_EQ(again.views_rendered, 0);
    } else {
      // All views its own, `done` of them already done.
      EXPECT_EQ(again.views_shard, kViews);
      EXPECT_EQ(again.views_rendered, kViews - done);
    }
    ASSERT_TRUE(same_files(ref, out));
  }
  std::printf("fault injection: %d of %d points tested%s, %.1f s\n", tested, N,
              all ? "" : " (views 0 and last; LFSIM_TEST_ALL_FAULT_POINTS=1 for all)", seconds_since(t0));
}

// 3. SIGKILL at random moments, on the same folder, until a run finishes.
TEST_F(ResumeShard, KillAtRandomMoments) {
  const auto t_start = std::chrono::steady_clock::now();
  const fs::path ref = dir("kill-ref");
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = run(simulate_args(rig_kill_, ref));
  double T = seconds_since(t0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("kill rig, uninterrupted: %.2f s\n", T);

  const fs::path out = dir("kill");
  std::mt19937 rng(20240607);
  std::uniform_real_distribution<double> fraction(0.1, 1.0);
  constexpr int kMaxKills = 15;
  int kills = 0, partial_kills = 0, runs = 0;
  int done_before = 0;
  std::string history;
  int remeasured = 0;
  for (;;) {
    ++runs;
    const auto run_start = std::chrono::steady_clock::now();
    const auto args = simulate_args(rig_kill_, out, false);
    LfsimProcess process(args, g_log_dir);
    ASSERT_TRUE(process.started());
    bool exited = false;
    if (kills < kMaxKills) {
      // The first kill mid-run: as soon as the first view is done (its log
      // entry appears, polled every millisecond), whatever the machine's
      // speed. A kill at a fraction of the
      // uninterrupted time T would land before the first view whenever the
      // machine is busier than when T was measured (the process start alone
      // varies by seconds on a shared machine), and then no kill of the loop
      // lands between views. The other kills: at a random fraction of T,
      // anywhere in the run.
      const double f = kills == 0 ? 0.0 : fraction(rng);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(f * T);
      for (;;) {
        if (process.exited()) {
          exited = true;
          break;
        }
        if (kills == 0 ? views_done(out) > 0 : std::chrono::steady_clock::now() >= deadline) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(kills == 0 ? 1 : 5));
      }
      if (!exited) process.kill();
    }
    const Result finished = process.wait();
    const int code = finished.exit_code;
    const std::string& err = finished.err;
    // The first run finished before its kill: this thread was not scheduled
    // for the whole run. Take this run's time for T and start again on an
    // empty folder (a few times).
    if (code == 0 && kills == 0 && remeasured < 5) {
      T = seconds_since(run_start);
      ++remeasured;
      std::printf("kill rig finished before the first kill: uninterrupted time now %.2f s\n", T);
      fs::remove_all(out);
      continue;
    }
    // Whatever the run got to, it saw the views done before it.
    const int seen = already_done(err);
    if (seen >= 0) {
      EXPECT_EQ(seen, done_before) << "run " << runs << ":\n" << err;
    }
    if (code == 0) {
      if (done_before == kKillViews) {
        EXPECT_NE(err.find("already finished"), std::string::npos) << "run " << runs << ":\n" << err;
      } else {
        EXPECT_EQ(views_rendered(err), kKillViews - done_before) << "run " << runs << ":\n" << err;
      }
      history += " finished";
      break;
    }
    ASSERT_EQ(code, 128 + SIGKILL) << "run " << runs << ":\n" << err;
    ++kills;
    EXPECT_TRUE(consistent(out)) << "after kill " << kills;
    // A kill after the manifest is written leaves a finished dataset (the
    // partial folder is already gone): every view is done.
    const int done = fs::exists(out / "dataset.json") ? kKillViews : views_done(out);
    EXPECT_GE(done, done_before);
    if (done > 0 && done < kKillViews) ++partial_kills;
    done_before = done;
    history += " " + std::to_string(done);
  }
  std::printf("kill loop: %d kills, views done after each:%s; %.1f s\n", kills, history.c_str(),
              seconds_since(t_start));
  EXPECT_GT(partial_kills, 0) << "no kill landed between views; the loop tested nothing";
  EXPECT_TRUE(same_files(ref, out));
}

// 4. Shards merged (in any order) equal the single run; merge refuses what
// cannot make that dataset; the thread count changes nothing.
TEST_F(ResumeShard, ShardAndMerge) {
  const fs::path& ref = reference();
  std::vector<fs::path> shards;
  for (int k = 1; k <= 3; ++k) {
    const fs::path s = dir("shard" + std::to_string(k));
    auto args = simulate_args(rig_, s);
    args.insert(args.end(), {"--shard", std::to_string(k) + "/3"});
    const Result r = run(args);
    ASSERT_EQ(r.exit_code, 0) << command(args) << "\n" << r.err;
    EXPECT_TRUE(fs::exists(s / "shard.json"));
    EXPECT_FALSE(fs::exists(s / "dataset.json"));
    EXPECT_FALSE(fs::exists(s / ".lfsim-partial"));
    shards.push_back(s);
  }
  auto merge = [&](const std::vector<fs::path>& in, const fs::path& out) {
    std::vector<std::string> a = {"merge"};
    for (const auto& p : in) a.push_back(p.string());
    a.insert(a.end(), {"-o", out.string(), "-q"});
    return run(a);
  };
  {
    const fs::path out = dir("merged");
    const Result r = merge(shards, out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(same_files(ref, out));
  }
  {
    const fs::path out = dir("merged-reordered");
    const Result r = merge({shards[2], shards[0], shards[1]}, out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(same_files(ref, out));
  }

  // Rerunning a finished shard is a no-op; another shard's command refuses it.
  {
    const auto before = snapshot(shards[0], true);
    auto args = simulate_args(rig_, shards[0]);
    args.insert(args.end(), {"--shard", "1/3"});
    const Result same = run(args);
    EXPECT_EQ(same.exit_code, 0) << same.err;
    args.back() = "2/3";
    const Result other = run(args);
    EXPECT_EQ(other.exit_code, 2) << "shard 2/3 into the folder of shard 1/3:\n" << other.err;
    EXPECT_TRUE(same_snapshot(before, snapshot(shards[0], true)));
  }

  // Refusals: exit 2, a message saying why, and no dataset written.
  auto refused = [&](const std::vector<fs::path>& in, const std::string& why, const std::string& what) {
    SCOPED_TRACE(what);
    const fs::path out = dir("merge-refused");
    const Result r = merge(in, out);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(why), std::string::npos) << "expected '" << why << "' in:\n" << r.err;
    EXPECT_FALSE(fs::exists(out / "dataset.json"));
  };
  refused({shards[0], shards[2]}, "missing", "a missing shard");
  refused({shards[0], shards[1], shards[2], shards[1]}, "given twice", "a duplicated shard");

  const fs::path other = dir("shard2-seed6");
  {
    const Result r = run({"simulate", rig_other_.string(), "-o", other.string(), "-q", "--shard", "2/3"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  refused({shards[0], other, shards[2]}, "another rig", "a shard of another rig");

  const fs::path unfinished = dir("shard2-unfinished");
  {
    const Result r =
        run({"simulate", rig_.string(), "-o", unfinished.string(), "-q", "--shard", "2/3"}, {"LFSIM_FAULT_AT=8"});
    ASSERT_EQ(r.exit_code, 137) << r.err;
  }
  refused({shards[0], unfinished, shards[2]}, "no shard.json", "an unfinished shard");
  refused({shards[0], unfinished, shards[2]}, unfinished.string(), "an unfinished shard, named");
}

TEST_F(ResumeShard, ThreadCountChangesNothing) {
  const fs::path& ref = reference();
  for (const char* t : {"1", "2"}) {
    const fs::path out = dir(std::string("threads") + t);
    auto args = simulate_args(rig_, out);
    args.insert(args.end(), {"-t", t});
    const Result r = run(args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(same_files(ref, out)) << "-t " << t;
  }
}

// 5. What simulate refuses to resume, and the finished dataset left alone.
TEST_F(ResumeShard, ResumeRefusals) {
  const fs::path& ref = reference();
  {
    SCOPED_TRACE("a partial run of another rig");
    const fs::path out = dir("partial-other");
    const Result killed = run(simulate_args(rig_other_, out), {"LFSIM_FAULT_AT=12"});
    ASSERT_EQ(killed.exit_code, 137) << killed.err;
    const auto before = snapshot(out, true);
    const Result r = run(simulate_args(rig_, out));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(out.string()), std::string::npos) << r.err;
    EXPECT_TRUE(same_snapshot(before, snapshot(out, true))) << "the refused folder was changed";
  }
  {
    SCOPED_TRACE("a non-empty unrelated folder");
    const fs::path out = dir("unrelated");
    fs::create_directories(out);
    spit(out / "notes.txt", "not a dataset\n");
    const Result r = run(simulate_args(rig_, out));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(out.string()), std::string::npos) << r.err;
    EXPECT_TRUE(same_snapshot(Snapshot{{"notes.txt", "not a dataset\n"}}, snapshot(out, true)));
  }
  {
    SCOPED_TRACE("a finished dataset");
    const fs::path out = dir("finished");
    fs::copy(ref, out, fs::copy_options::recursive);
    const auto before = snapshot(out, true);
    const Result r = run(simulate_args(rig_, out, false));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("already finished"), std::string::npos) << r.err;
    EXPECT_TRUE(same_snapshot(before, snapshot(out, true))) << "rerunning a finished dataset changed it";
    // The same folder for another rig: refused, untouched.
    const Result other = run(simulate_args(rig_other_, out));
    EXPECT_EQ(other.exit_code, 2) << other.err;
    EXPECT_NE(other.err.find(out.string()), std::string::npos) << other.err;
    EXPECT_TRUE(same_snapshot(before, snapshot(out, true)));
  }
}

}  // namespace
