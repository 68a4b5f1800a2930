// Runs the lfsim binary (LFSIM_BINARY) as a subprocess, for every test that
// goes through the command line (exit codes, messages, files written, runs
// killed part-way). No shell: arguments are passed as they are (posix_spawn).
// stdout and stderr go to stdout.txt and stderr.txt in a folder the caller
// names. The child gets this process's environment without any LFSIM_FAULT_*
// variable (core/fault.h: only the test decides where a run fails), plus the
// entries in `env`.
//
//   LfsimRun r = run_lfsim({"calibrate", ds.string()}, logs);   // waits
//   LfsimProcess p({"simulate", ...}, logs);  ...  p.kill();  r = p.wait();
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

extern char** environ;

namespace lfsim::test {

struct LfsimRun {
  int exit_code = -1;  // the exit status, 128 + the signal that ended it, -1 when it did not start
  std::string out, err;
  double wall_s = 0;  // from start to exit
  double cpu_s = 0;   // the child's user + system time (the machine may be shared)
};

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// One lfsim process, started by the constructor. The destructor kills and
// reaps a process still running, so a failed assertion leaves none behind.
class LfsimProcess {
 public:
  LfsimProcess(const std::vector<std::string>& args, const std::filesystem::path& dir,
               const std::vector<std::string>& env = {})
      : out_path_(dir / "stdout.txt"), err_path_(dir / "stderr.txt"), t0_(std::chrono::steady_clock::now()) {
    std::filesystem::create_directories(dir);
    std::vector<std::string> argv_storage = {LFSIM_BINARY};
    argv_storage.insert(argv_storage.end(), args.begin(), args.end());
    std::vector<std::string> env_storage;
    for (char** e = environ; *e; ++e)
      if (std::strncmp(*e, "LFSIM_FAULT_", 12) != 0) env_storage.emplace_back(*e);
    env_storage.insert(env_storage.end(), env.begin(), env.end());
    std::vector<char*> argv, envp;
    for (std::string& s : argv_storage) argv.push_back(s.data());
    argv.push_back(nullptr);
    for (std::string& s : env_storage) envp.push_back(s.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, LFSIM_BINARY, &actions, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
      ADD_FAILURE() << "cannot start " << LFSIM_BINARY << ": " << std::strerror(rc);
      pid_ = -1;
    }
  }
  ~LfsimProcess() {
    if (pid_ <= 0 || exited_) return;
    ::kill(pid_, SIGKILL);
    reap(0);
  }
  LfsimProcess(const LfsimProcess&) = delete;
  LfsimProcess& operator=(const LfsimProcess&) = delete;

  bool started() const { return pid_ > 0; }
  // True once the process has exited (without waiting for it).
  bool exited() {
    if (pid_ > 0 && !exited_) reap(WNOHANG);
    return exited_;
  }
  void kill() {
    if (pid_ > 0 && !exited_) ::kill(pid_, SIGKILL);
  }
  // Waits for the exit and reads what it wrote.
  LfsimRun wait() {
    if (pid_ > 0 && !exited_) reap(0);
    run_.out = read_text(out_path_);
    run_.err = read_text(err_path_);
    return run_;
  }

 private:
  void reap(int flags) {
    int status = 0;
    rusage ru{};
    if (wait4(pid_, &status, flags, &ru) != pid_) return;
    exited_ = true;
    run_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    run_.cpu_s = ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec + ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec;
    if (WIFEXITED(status)) run_.exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) run_.exit_code = 128 + WTERMSIG(status);
  }

  std::filesystem::path out_path_, err_path_;
  std::chrono::steady_clock::time_point t0_;
  pid_t pid_ = -1;
  bool exited_ = false;
  LfsimRun run_;
};

// Runs `lfsim ARGS` to the end; its stdout and stderr stay in `dir`.
inline LfsimRun run_lfsim(const std::vector<std::string>& args, const std::filesystem::path& dir,
                          const std::vector<std::string>& env = {}) {
  return LfsimProcess(args, dir, env).wait();
}

}  // namespace lfsim::test
