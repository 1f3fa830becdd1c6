// read_lcm_log on logs written here with lcm::LogFile: which messages
// become rows, and the errors for logs that cannot give a record table.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <lcm/lcm-cpp.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

#include "gpmpc/experiment/lcm_log_records.hpp"
#include "gpmpc/experiment/paper_experiments.hpp"

namespace ex = gpmpc::experiment;

namespace {

class LogWriter {
 public:
  explicit LogWriter(const std::string& path) : log_(path, "w") { REQUIRE(log_.good()); }

  template <class Message>
  void write(const std::string& channel, const Message& m) {
    std::vector<unsigned char> bytes(static_cast<std::size_t>(m.getEncodedSize()));
    REQUIRE(m.encode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size()));
    write_raw(channel, bytes);
  }
  void write_raw(const std::string& channel, std::vector<unsigned char> bytes) {
    lcm::LogEvent event;
    event.eventnum = next_++;
    event.timestamp = 1000 * next_;
    event.channel = channel;
    event.datalen = static_cast<int32_t>(bytes.size());
    event.data = bytes.data();
    REQUIRE(log_.writeEvent(&event) == 0);
  }

 private:
  lcm::LogFile log_;
  std::int64_t next_ = 0;
};

gpmpc::arm_state_t state(std::int64_t seq) {
  gpmpc::arm_state_t s{};
  s.utime = seq * 10000;
  s.seq = seq;
  s.num_joints = 2;
  s.q[0] = 0.1 * static_cast<double>(seq);
  s.q[1] = -0.2;
  s.qd[0] = 0.5;
  return s;
}

gpmpc::arm_command_t command(std::int64_t seq, std::int64_t utime, std::int64_t state_seq, std::int32_t flags = 0) {
  gpmpc::arm_command_t c{};
  c.utime = utime;
  c.seq = seq;
  c.state_seq = state_seq;
  c.state_utime = state_seq * 10000;
  c.num_joints = 2;
  c.tau[0] = 1.0 + static_cast<double>(seq);
  c.tau[1] = -2.0;
  c.flags = flags;
  return c;
}

gpmpc::controller_status_t status(std::int64_t seq, std::int64_t utime, std::int64_t state_seq, std::int32_t mode,
                                  double skill_time_s, std::int32_t iterations = 0) {
  gpmpc::controller_status_t s{};
  s.utime = utime;
  s.seq = seq;
  s.state_seq = state_seq;
  s.mode = mode;
  s.qp_status = gpmpc::controller_status_t::QP_OPTIMAL;
  s.qp_iterations = iterations;
  s.active_set_size = 1;
  s.step_time_us = 30.0 + static_cast<double>(seq);
  s.num_tracked = 2;
  s.skill_time_s = skill_time_s;
  s.deadline_misses = 4;
  s.rejected[2] = 7;
  return s;
}

// One file per process, so that two build trees' tests never share it.
std::string temp_log(const char* name) {
  return (std::filesystem::temp_directory_path() /
          (std::string("gpmpc-test-") + name + "-" + std::to_string(::getpid()) + ".lcmlog"))
      .string();
}

constexpr std::int32_t kRunning = gpmpc::controller_status_t::MODE_RUNNING_SKILL;

}  // namespace

TEST_CASE("an LCM log becomes one row per controller step, with the answered state", "[lcm_log]") {
  const ex::Experiment e = ex::paper_experiment("planar-joint", false);
  const std::string path = temp_log("rows");
  {
    LogWriter log(path);
    log.write("ARM_STATE", state(0));
    log.write("ARM_STATE", state(0));  // a lock-step re-send
    log.write("CONTROLLER_STATUS", status(0, 5, -1, gpmpc::controller_status_t::MODE_WAITING_FOR_STATE, 0.0));
    std::int64_t daemon_step = 1;
    for (std::int64_t k = 0; k < 4; ++k, ++daemon_step) {
      const std::int64_t utime = 100 + daemon_step;
      const std::int32_t flags =
          k == 2 ? gpmpc::arm_command_t::FLAG_QP_RELAXED | gpmpc::arm_command_t::FLAG_FALLBACK : 0;
      log.write("ARM_COMMAND", command(k, utime, k, flags));
      if (k == 1) log.write("ARM_COMMAND", command(k, utime, k));  // re-sent command: same seq
      log.write("CONTROLLER_STATUS", status(daemon_step, utime, k, kRunning, 0.01 * static_cast<double>(k),
                                            3 + static_cast<std::int32_t>(k)));
      log.write("ARM_STATE", state(k + 1));
    }
    // A safe-hold step, a step past the skill's end, garbage and a foreign channel.
    log.write("ARM_COMMAND", command(4, 200, 4));
    log.write("CONTROLLER_STATUS", status(5, 200, 4, gpmpc::controller_status_t::MODE_SAFE_HOLD, 0.04));
    log.write("ARM_COMMAND", command(5, 201, 4));
    log.write("CONTROLLER_STATUS",
              status(6, 201, 4, gpmpc::controller_status_t::MODE_HOLDING_FINAL_POSE, e.spec.duration_s + 0.5));
    log.write_raw("ARM_STATE", {1, 2, 3});
    // Stray messages that decode: a state of another arm with a real seq,
    // and a command no status joins (utime 0).
    gpmpc::arm_state_t stray = state(2);
    stray.num_joints = 7;
    log.write("ARM_STATE", stray);
    log.write("ARM_COMMAND", command(0, 0, 0));
    log.write_raw("SOMETHING_ELSE", {4});
  }
  const ex::LogRun run = ex::read_lcm_log(path, e.world, e.spec);
  std::remove(path.c_str());

  REQUIRE(run.table.rows.size() == 4);
  CHECK(run.states == 5);
  CHECK(run.state_republishes == 1);
  CHECK(run.commands == 6);
  CHECK(run.statuses == 7);
  CHECK(run.safe_hold_steps == 1);
  CHECK(run.steps_after_skill == 1);
  CHECK(run.undecodable_events == 1);
  CHECK(run.other_channel_events == 1);
  CHECK(run.implausible_states == 1);
  CHECK(run.lost_states == 0);
  CHECK(run.lost_commands == 0);
  CHECK(run.steps_without_state == 0);
  CHECK(run.deadline_misses == 4);
  CHECK(run.states_rejected.at(2) == 7);
  for (int k = 0; k < 4; ++k) {
    const ex::StepRecord& r = run.table.rows[static_cast<std::size_t>(k)];
    CHECK(r.step == k);
    CHECK(r.t_s == Approx(0.01 * k));
    CHECK(r.q_rad(0) == 0.1 * k);
    CHECK(r.q_rad(1) == -0.2);
    CHECK(r.qd_radps(0) == 0.5);
    CHECK(r.tau_nm(0) == 1.0 + k);
    CHECK(r.qp_iterations == 3 + k);
    CHECK(r.total_us == 31.0 + k);
    // Joint space: the true outputs are the joint angles themselves.
    CHECK(r.y(0) == r.q_rad(0));
    CHECK(r.relaxed == (k == 2));
    CHECK((r.fallback != gpmpc::core::MpcFallback::kNone) == (k == 2));
  }
  CHECK_FALSE(run.missing_fields.empty());
}

TEST_CASE("an LCM log that cannot give a record table is refused by name", "[lcm_log]") {
  const ex::Experiment e = ex::paper_experiment("planar-joint", false);

  SECTION("no status at all") {
    const std::string path = temp_log("no-status");
    {
      LogWriter log(path);
      log.write("ARM_STATE", state(0));
    }
    CHECK_THROWS_WITH(ex::read_lcm_log(path, e.world, e.spec),
                      Catch::Contains(path) && Catch::Contains("CONTROLLER_STATUS"));
    std::remove(path.c_str());
  }
  SECTION("a command answering a state the log does not hold") {
    const std::string path = temp_log("missing-state");
    {
      LogWriter log(path);
      log.write("ARM_COMMAND", command(0, 100, 9));
      log.write("CONTROLLER_STATUS", status(0, 100, 9, kRunning, 0.0));
    }
    // The step is left out (its state was lost), which leaves none.
    CHECK_THROWS_WITH(ex::read_lcm_log(path, e.world, e.spec), Catch::Contains("no controller step"));
    std::remove(path.c_str());
  }
  SECTION("the wrong joint count") {
    const std::string path = temp_log("joints");
    {
      LogWriter log(path);
      log.write("ARM_STATE", state(0));
      gpmpc::arm_command_t c = command(0, 100, 0);
      c.num_joints = 4;
      log.write("ARM_COMMAND", c);
      log.write("CONTROLLER_STATUS", status(0, 100, 0, kRunning, 0.0));
    }
    CHECK_THROWS_WITH(ex::read_lcm_log(path, e.world, e.spec), Catch::Contains("4 joints"));
    std::remove(path.c_str());
  }
  SECTION("not a log") {
    const std::string path = temp_log("text");
    std::FILE* f = std::fopen(path.c_str(), "w");
    REQUIRE(f != nullptr);
    std::fputs("not an LCM log\n", f);
    std::fclose(f);
    CHECK_THROWS(ex::read_lcm_log(path, e.world, e.spec));
    std::remove(path.c_str());
  }
  SECTION("missing file") {
    CHECK_THROWS_WITH(ex::read_lcm_log("/nonexistent/run.lcmlog", e.world, e.spec),
                      Catch::Contains("/nonexistent/run.lcmlog"));
  }
}
