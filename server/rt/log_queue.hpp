// Logging from the real-time thread: format into a fixed-size record and push it onto an SPSC
// queue; a non-real-time thread pops the records and hands them to the logging library.
#pragma once

#include <cstdarg>
#include <cstdint>
#include <cstdio>

#include "rt/spsc_queue.hpp"

namespace kudaku::rt {

enum class LogLevel : std::uint8_t { kTrace, kDebug, kInfo, kWarn, kError };

struct LogRecord {
  std::int64_t time_ns = 0;  ///< CLOCK_MONOTONIC when it was pushed
  LogLevel level = LogLevel::kInfo;
  char text[239] = {};
};

class LogQueue {
 public:
  /// printf-style; the text is truncated to fit. snprintf with plain conversions (%d, %s, %f,
  /// %llu, %g) does not allocate in glibc. Returns false when the queue was full (dropped).
  bool push(std::int64_t time_ns, LogLevel level, const char* fmt, ...) noexcept
      __attribute__((format(printf, 4, 5))) {
    LogRecord r;
    r.time_ns = time_ns;
    r.level = level;
    va_list args;
    va_start(args, fmt);
    std::vsnprintf(r.text, sizeof r.text, fmt, args);
    va_end(args);
    return queue_.try_push(r);
  }

  bool pop(LogRecord& out) noexcept { return queue_.try_pop(out); }
  std::uint64_t dropped() const noexcept { return queue_.dropped(); }

 private:
  SpscQueue<LogRecord, 256> queue_;
};

}  // namespace kudaku::rt
