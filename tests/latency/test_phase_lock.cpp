// The device's phase lock against a simulated server and link: a 1 kHz server grid with wake-up
// lateness and step times, commands that take a random time to arrive (a few of them far too
// long), lost feedback. Discrete events on a simulated clock with fixed seeds: counts, not wall
// time. The lock must learn the grid, aim one command at each tick, judge exactly the commands
// the simulated server judged, and settle its lead near the bulk of the delays.
#include "kudaku_client/phase_lock.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <queue>
#include <random>
#include <vector>

namespace kudaku::client {
namespace {

constexpr int64_t kP = 1'000'000;
constexpr int64_t kT0 = 10'000'123'457;

struct Sim {
  explicit Sim(uint64_t seed, PhaseLockConfig cfg = {}) : rng(seed), lock(cfg) {}

  std::mt19937_64 rng;
  PhaseLock lock;
  double u() { return std::uniform_real_distribution<double>(0, 1)(rng); }
  int64_t exp_ns(double mean_ns) {
    return static_cast<int64_t>(std::exponential_distribution<double>(1.0 / mean_ns)(rng));
  }

  // The link: the time a command takes from its sample to the server's reader.
  double stall_ratio = 0.02;
  int64_t transit_shift_ns = 0;
  int64_t transit() {
    if (u() < stall_ratio) return 300'000 + static_cast<int64_t>(u() * 2'700'000);
    return transit_shift_ns + 35'000 + exp_ns(8'000);
  }
  double feedback_loss = 0.03;

  // Events in time order: ticks of the server, the device's wake-ups, deliveries to the client.
  enum class Kind { kTick, kDevice, kFeedback, kStatus, kArrive };
  struct Event {
    int64_t t;
    uint64_t order;
    Kind kind;
    int64_t k;  // tick index, or seq for kArrive
    bool operator>(const Event& o) const { return t != o.t ? t > o.t : order > o.order; }
  };
  std::priority_queue<Event, std::vector<Event>, std::greater<>> events;
  uint64_t order = 0;
  void at(int64_t t, Kind kind, int64_t k) { events.push({t, order++, kind, k}); }

  // Server state
  uint64_t latest_seq = 0;  // newest command in the server's reader
  int64_t latest_time = 0;
  std::map<int64_t, kudaku_ToolFeedback> fb_of_tick;
  std::map<int64_t, kudaku_SimStatus> status_of_tick;
  std::map<uint64_t, int64_t> sample_time;  // seq -> client_time_ns
  // Device state
  uint64_t seq = 0;
  std::map<uint64_t, int64_t> planned_tick;  // seq -> the tick index it aimed at
  std::vector<double> leads;
  // Ground truth of the judged commands (feedback of the aimed-at tick delivered).
  uint64_t truth_made = 0, truth_missed = 0, planned_ticks_twice = 0;
  std::map<int64_t, uint64_t> seq_of_tick;

  void tick(const Event& e) {
    const int64_t wake = exp_ns(12'000);
    const int64_t step = 40'000 + exp_ns(10'000);
    const int64_t take = e.t + wake + 2'000;
    // The tick takes the newest command to have arrived by `take`: the take is an event of its
    // own (index -1 - k), after the arrivals before it.
    kudaku_ToolFeedback fb{};
    fb.tool_id = 1;
    fb.tick = static_cast<uint64_t>(e.k) + 1;
    fb.server_time_ns = take + step + 3'000;
    kudaku_SimStatus st{};
    st.tick = fb.tick;
    st.run_state = kudaku_RUN_STATE_RUNNING;
    st.wake_lateness_ns = wake;
    st.step_compute_ns = step;
    st.server_time_ns = fb.server_time_ns + 2'000;
    fb_of_tick[e.k] = fb;
    status_of_tick[e.k] = st;
    at(take, Kind::kTick, -1 - e.k);
  }

  void take(int64_t k) {
    kudaku_ToolFeedback& fb = fb_of_tick[k];
    fb.applied_seq = latest_seq;
    fb.applied_client_time_ns = latest_seq ? sample_time[latest_seq] : 0;
    const bool delivered = u() >= feedback_loss;
    if (delivered) at(fb.server_time_ns + 40'000 + exp_ns(10'000), Kind::kFeedback, k);
    at(status_of_tick[k].server_time_ns + 40'000 + exp_ns(10'000), Kind::kStatus, k);
    const auto it = seq_of_tick.find(k);
    if (delivered && it != seq_of_tick.end()) (fb.applied_seq >= it->second ? truth_made : truth_missed)++;
  }

  void device(const Event& e) {
    const int64_t now = e.t;
    if (!lock.locked()) {  // a free 1 ms schedule until locked
      send(now);
      at(now + kP, Kind::kDevice, 0);
      return;
    }
    const PhaseLock::Slot s = lock.plan(seq + 1, now);
    const int64_t k = (s.deadline_ns - kT0 + kP / 2) / kP;
    if (seq_of_tick.count(k)) ++planned_ticks_twice;
    seq_of_tick[k] = seq + 1;
    leads.push_back(static_cast<double>(lock.lead_ns()));
    at(s.send_at_ns + exp_ns(8'000), Kind::kDevice, 1);  // wakes a little late
  }

  void send(int64_t now) {
    ++seq;
    sample_time[seq] = now;
    at(now + transit(), Kind::kArrive, static_cast<int64_t>(seq));
  }

  void feedback(const Event& e) { lock.on_feedback(fb_of_tick.at(e.k)); }

  // Runs the simulation on to the deadline of tick `end`. The device's events: kind 0 plans (or,
  // not locked yet, sends on a free schedule), kind 1 is the wake-up to sample and send, after
  // which it plans the next command.
  void advance(int64_t end) {
    if (next_tick == 0) at(kT0 - 300'000, Kind::kDevice, 0);
    for (; next_tick < end; ++next_tick) at(kT0 + next_tick * kP, Kind::kTick, next_tick);
    while (!events.empty() && events.top().t <= kT0 + end * kP) {
      const Event e = events.top();
      events.pop();
      switch (e.kind) {
        case Kind::kTick:
          if (e.k >= 0) tick(e); else take(-1 - e.k);
          break;
        case Kind::kDevice:
          if (e.k == 1) send(e.t);
          device(Event{e.t + 5'000, 0, Kind::kDevice, 0});  // the next plan, after the write
          break;
        case Kind::kArrive:
          if (static_cast<uint64_t>(e.k) > latest_seq) latest_seq = static_cast<uint64_t>(e.k);
          break;
        case Kind::kFeedback: feedback(e); break;
        case Kind::kStatus: lock.on_status(status_of_tick.at(e.k)); break;
      }
    }
  }
  int64_t next_tick = 0;
};

double mean_of_last(const std::vector<double>& v, std::size_t n) {
  double sum = 0;
  for (std::size_t i = v.size() - n; i < v.size(); ++i) sum += v[i];
  return sum / static_cast<double>(n);
}

TEST(PhaseLock, LocksAimsOneCommandPerTickAndJudgesThemAsTheServerDid) {
  Sim s(1);
  s.advance(20'000);
  ASSERT_TRUE(s.lock.locked());
  EXPECT_NEAR(s.lock.fit().period_ns, static_cast<double>(kP), 5.0);
  EXPECT_EQ(s.planned_ticks_twice, 0u);
  const PhaseLock::Stats st = s.lock.stats();
  EXPECT_GT(st.planned, 19'000u);
  // Exactly the commands whose tick's feedback arrived, judged as the server applied them.
  EXPECT_EQ(st.made, s.truth_made);
  EXPECT_EQ(st.missed, s.truth_missed);
  EXPECT_GT(st.made + st.missed, st.planned * 9 / 10);
  EXPECT_LT(st.made + st.missed, st.planned);  // 3 % of the feedback was lost
}

TEST(PhaseLock, SettlesItsLeadJustAboveTheBulkOfTheDelays) {
  Sim s(2);
  s.advance(20'000);
  // The bulk: 35 us + ~8 us transit, ~8 us late device wake-up, minus ~12 us server wake-up.
  const double settled = mean_of_last(s.leads, 5'000);
  EXPECT_GT(settled, 30'000.0);
  EXPECT_LT(settled, 130'000.0);
  const PhaseLock::Stats st = s.lock.stats();
  const double miss = static_cast<double>(st.missed) / static_cast<double>(st.made + st.missed);
  EXPECT_GT(miss, 0.02);  // the stalls are there
  EXPECT_LT(miss, 0.15);
  EXPECT_GE(st.lead_min_ns, 20'000);
  EXPECT_LE(st.lead_max_ns, 500'000);
}

TEST(PhaseLock, BacksOffWhenTheLinkSlowsDown) {
  Sim s(3);
  s.advance(10'000);
  const int64_t before = s.lock.lead_ns();
  s.transit_shift_ns = 200'000;
  // The same simulation for another 10 s on the slower link.
  const std::size_t n0 = s.leads.size();
  s.advance(20'000);
  ASSERT_GT(s.leads.size(), n0 + 5'000);
  EXPECT_GT(s.leads[n0 + 1'000], static_cast<double>(before) + 150'000.0);
  const double settled = mean_of_last(s.leads, 3'000);
  EXPECT_GT(settled, 200'000.0);
  EXPECT_LT(settled, 340'000.0);
}

TEST(PhaseLock, AFixedLeadIsKeptAndStillCounted) {
  Sim s(4, PhaseLockConfig::fixed(150'000));
  s.advance(5'000);
  const PhaseLock::Stats st = s.lock.stats();
  EXPECT_EQ(st.lead_min_ns, 150'000);
  EXPECT_EQ(st.lead_max_ns, 150'000);
  EXPECT_EQ(st.made, s.truth_made);
  EXPECT_EQ(st.missed, s.truth_missed);
  EXPECT_GT(st.made, 4'000u);
}

TEST(PhaseLock, NotLockedWithoutAStatusStream) {
  PhaseLock lock;
  EXPECT_FALSE(lock.locked());
  kudaku_ToolFeedback fb{};
  fb.tick = 5;
  fb.applied_seq = 3;
  fb.server_time_ns = kT0;
  EXPECT_EQ(lock.on_feedback(fb), 0);
  const PhaseLock::Slot slot = lock.plan(1, kT0);
  EXPECT_EQ(slot.send_at_ns, kT0);  // not locked: now
  EXPECT_EQ(lock.stats().planned, 0u);
  kudaku_SimStatus st{};
  st.run_state = kudaku_RUN_STATE_LOADING;
  EXPECT_FALSE(lock.on_status(st).used);  // a loading server's status says nothing
}

}  // namespace
}  // namespace kudaku::client
