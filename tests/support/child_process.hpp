// A child process for end-to-end tests: started with fork/exec, its output in files, stopped
// (SIGTERM, then SIGKILL) on destruction. Shared by the end-to-end tests.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

namespace kudaku::test {

class Child {
 public:
  /// Runs argv[0] with stdout in `out` and stderr in `err` (in `out` too when `err` is empty);
  /// `display`, when given, is its DISPLAY.
  Child(std::vector<std::string> argv, const std::string& out, const std::string& err = "",
        const std::string& display = "") {
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fo = ::creat(out.c_str(), 0644);
      const int fe = err.empty() ? fo : ::creat(err.c_str(), 0644);
      if (fo >= 0) ::dup2(fo, 1);
      if (fe >= 0) ::dup2(fe, 2);
      if (!display.empty()) ::setenv("DISPLAY", display.c_str(), 1);
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const noexcept { return pid_; }
  /// The waitpid status of the ended child (WIFSIGNALED, WTERMSIG...), after running() or wait().
  int status() const noexcept { return status_; }

  bool running() {
    if (pid_ <= 0) return false;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = st;
      pid_ = -1;
      return false;
    }
    return true;
  }
  /// Waits up to `timeout_s` for the exit; returns the exit code, or -1 (then it is killed).
  int wait(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running()) {
      if (std::chrono::steady_clock::now() > end) {
        stop();
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
  }
  void stop() {
    if (!running()) return;
    ::kill(pid_, SIGTERM);
    for (int i = 0; i < 150 && running(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (running()) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status_, 0);
      pid_ = -1;
    }
  }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
};

}  // namespace kudaku::test
