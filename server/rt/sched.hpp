// Scheduling, CPU affinity and memory locking for the real-time thread (init phase only).
//
// Each call returns an empty string on success or a one-line explanation of what failed and
// why (errno text, and the usual remedy), so the caller can log a clear warning and go on: on a
// machine without CAP_SYS_NICE / CAP_IPC_LOCK the server still runs, just without the guarantee.
#pragma once

#include <pthread.h>

#include <cstddef>
#include <string>

namespace kudaku::rt {

/// Puts the calling thread under SCHED_FIFO at `priority` (1..99). 0: leave it SCHED_OTHER.
std::string set_fifo_priority(int priority);

/// Pins the calling thread to CPU `cpu` (>= 0). -1: leave the affinity alone.
std::string set_cpu_affinity(int cpu);

/// mlockall(MCL_CURRENT | MCL_FUTURE) and glibc tuning so that freed memory is not returned to
/// the kernel (no trim, no mmap for big blocks): later page faults and munmap calls cannot stall
/// the tick.
std::string lock_memory();

/// Touches `bytes` of stack now so the pages exist (and are locked) before the loop runs.
void prefault_stack(std::size_t bytes = std::size_t{256} * 1024) noexcept;

/// Gives thread `other` the calling thread's CPU affinity and, when the caller is SCHED_FIFO or
/// SCHED_RR, its policy at `below` priority levels lower (at least the lowest). A thread that
/// serves the real-time thread (writes its outputs) then runs on its CPU as soon as it sleeps and
/// never preempts it. Returns a description of what failed, empty on success.
std::string follow_calling_thread(pthread_t other, int below);

/// True when `thread` runs under SCHED_FIFO or SCHED_RR (false also when it cannot be read).
bool is_real_time(pthread_t thread) noexcept;

/// Names the calling thread (visible in top -H, gdb); at most 15 characters are kept.
void set_thread_name(const char* name) noexcept;

}  // namespace kudaku::rt
