#include "rt/sched.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace kudaku::rt {

namespace {
std::string errno_text(int err) { return std::string(std::strerror(err)); }
}  // namespace

std::string set_fifo_priority(int priority) {
  if (priority == 0) return {};
  const int lo = sched_get_priority_min(SCHED_FIFO);
  const int hi = sched_get_priority_max(SCHED_FIFO);
  if (priority < lo || priority > hi) {
    return "SCHED_FIFO priority " + std::to_string(priority) + " is out of range [" +
           std::to_string(lo) + ", " + std::to_string(hi) + "]";
  }
  sched_param sp{};
  sp.sched_priority = priority;
  if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); err != 0) {
    return "cannot set SCHED_FIFO priority " + std::to_string(priority) + ": " + errno_text(err) +
           (err == EPERM ? " (needs root, CAP_SYS_NICE or an rtprio limit; running SCHED_OTHER)"
                         : "");
  }
  return {};
}

std::string set_cpu_affinity(int cpu) {
  if (cpu < 0) return {};
  if (cpu >= CPU_SETSIZE) return "CPU " + std::to_string(cpu) + " is out of range";
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (const int err = pthread_setaffinity_np(pthread_self(), sizeof set, &set); err != 0) {
    return "cannot pin the thread to CPU " + std::to_string(cpu) + ": " + errno_text(err);
  }
  return {};
}

std::string lock_memory() {
  // Keep freed memory in the process, so a free in a non-real-time thread cannot make a later
  // allocation fault pages in again.
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const int err = errno;
    return "mlockall failed: " + errno_text(err) +
           (err == EPERM || err == ENOMEM
                ? " (needs root, CAP_IPC_LOCK or a higher RLIMIT_MEMLOCK; memory stays pageable)"
                : "");
  }
  return {};
}

void prefault_stack(std::size_t bytes) noexcept {
  constexpr std::size_t kChunk = 4096;
  unsigned char page[kChunk];
  std::memset(page, 0, sizeof page);
  // The compiler must not drop the writes, nor turn the recursion into a loop.
  asm volatile("" : : "r"(page) : "memory");
  if (bytes > kChunk) prefault_stack(bytes - kChunk);
  asm volatile("" : : "r"(page) : "memory");
}

std::string follow_calling_thread(pthread_t other, int below) {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::string out;
  if (const int err = pthread_getaffinity_np(pthread_self(), sizeof set, &set); err != 0)
    out = "cannot read the CPU affinity: " + errno_text(err);
  else if (const int err2 = pthread_setaffinity_np(other, sizeof set, &set); err2 != 0)
    out = "cannot set the CPU affinity: " + errno_text(err2);
  int policy = SCHED_OTHER;
  sched_param sp{};
  if (const int err = pthread_getschedparam(pthread_self(), &policy, &sp); err != 0)
    return out + (out.empty() ? "" : "; ") + "cannot read the scheduling policy: " + errno_text(err);
  if (policy != SCHED_FIFO && policy != SCHED_RR) return out;
  sp.sched_priority = std::max(sched_get_priority_min(policy), sp.sched_priority - below);
  if (const int err = pthread_setschedparam(other, policy, &sp); err != 0)
    out += (out.empty() ? "" : "; ") + std::string("cannot set ") +
           (policy == SCHED_FIFO ? "SCHED_FIFO" : "SCHED_RR") + " priority " +
           std::to_string(sp.sched_priority) + ": " + errno_text(err);
  return out;
}

bool is_real_time(pthread_t thread) noexcept {
  int policy = SCHED_OTHER;
  sched_param sp{};
  if (pthread_getschedparam(thread, &policy, &sp) != 0) return false;
  return policy == SCHED_FIFO || policy == SCHED_RR;
}

void set_thread_name(const char* name) noexcept {
  char buf[16];
  std::strncpy(buf, name, sizeof buf - 1);
  buf[sizeof buf - 1] = '\0';
  (void)pthread_setname_np(pthread_self(), buf);
}

}  // namespace kudaku::rt
