// The output thread: writes what each tick handed off (every tool's ToolFeedback, then the
// SimStatus) with dds_write, so that the tick never calls into Cyclone's write path. That path
// takes items from freelists Cyclone shares between all threads of the process (the writer
// history's nodes, the RTPS messages; docs/safety.md, "Heap calls in the tick"), which another
// thread can leave empty for it, takes Cyclone's locks and sends on the socket. Here it runs on
// the tick's CPU one priority below it (ServerLoop::run), so it writes as soon as the tick sleeps.
// When it cannot run real-time (the tick is SCHED_OTHER), a second thread would reach the CPU only
// when the scheduler gets to it, often several ticks late and then in a burst that a device's
// keep-last-1 reader collapses: run() then stops it and writes each tick's set itself, after the
// tick (write_queued_outputs), and the tick is the same either way.
#include <time.h>

#include <spdlog/spdlog.h>

#include "app/server_loop.hpp"
#include "rt/periodic_clock.hpp"
#include "rt/sched.hpp"

namespace kudaku::server {

void ServerLoop::start_outputs() {
  if (output_thread_.joinable()) return;
  output_stop_.store(false);
  output_thread_ = std::thread([this] { output_main(); });
}

void ServerLoop::stop_output_thread() {
  if (!output_thread_.joinable()) return;
  output_stop_.store(true, std::memory_order_release);
  outputs_bell_.ring();
  output_thread_.join();
  // Sets queued meanwhile (the thread only stops when it found none left), in order.
  while (TickOutputs* o = outputs_->front()) {
    write_outputs(*o);
    outputs_->pop();
  }
}

void ServerLoop::output_main() noexcept {
  rt::set_thread_name("kudaku-output");
  for (;;) {
    const std::uint32_t ticket = outputs_bell_.ticket();
    if (TickOutputs* o = outputs_->front()) {  // every queued set, oldest first, before sleeping
      probe_round_begin(ProbedThread::kOutput);
      write_outputs(*o);
      probe_round_end(ProbedThread::kOutput);
      outputs_->pop();
      continue;
    }
    if (output_stop_.load(std::memory_order_acquire)) return;
    outputs_bell_.wait(ticket, 100'000'000);  // a ring wakes it; the timeout only bounds a stop
  }
}

void ServerLoop::write_outputs(TickOutputs& o) noexcept {
  std::uint64_t failures = 0;
  output_delay_.record(rt::monotonic_ns() - o.handed_ns);
  for (std::uint32_t i = 0; i < o.tools; ++i) {
    kudaku_ToolFeedback& fb = o.feedback[i];
    fb.server_time_ns = rt::monotonic_ns();
    if (fb_writer_.write(fb) != DDS_RETCODE_OK) ++failures;
  }
  o.status.server_time_ns = rt::monotonic_ns();
  if (status_writer_.write(o.status) != DDS_RETCODE_OK) ++failures;
  if (failures != 0) output_write_failures_.fetch_add(failures, std::memory_order_relaxed);
  outputs_sets_written_.fetch_add(1, std::memory_order_relaxed);
  outputs_written_seq_.store(o.seq, std::memory_order_release);
}

void ServerLoop::write_queued_outputs() noexcept {
  while (TickOutputs* o = outputs_->front()) {
    probe_round_begin(ProbedThread::kOutput);
    write_outputs(*o);
    probe_round_end(ProbedThread::kOutput);
    outputs_->pop();
  }
}

bool ServerLoop::flush_outputs(std::int64_t timeout_ns) noexcept {
  if (outputs_inline_) {  // the output thread is stopped: the caller writes (run()'s thread)
    write_queued_outputs();
    return true;
  }
  const std::uint64_t target = outputs_published_.load(std::memory_order_acquire);
  const std::int64_t end = rt::monotonic_ns() + timeout_ns;
  while (outputs_written_seq_.load(std::memory_order_acquire) < target) {
    if (!output_thread_.joinable() || rt::monotonic_ns() > end) return false;
    timespec ts{0, 20'000};
    nanosleep(&ts, nullptr);
  }
  return true;
}

}  // namespace kudaku::server
