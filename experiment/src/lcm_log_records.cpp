#include "gpmpc/experiment/lcm_log_records.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <stdexcept>

#include <lcm/lcm-cpp.hpp>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <gpmpc/controller_status_t.hpp>

namespace gpmpc::experiment {
namespace {

core::QpStatus qp_status_from_code(std::int32_t code) {
  switch (code) {
    case controller_status_t::QP_OPTIMAL: return core::QpStatus::kOptimal;
    case controller_status_t::QP_ITERATION_LIMIT: return core::QpStatus::kIterationLimit;
    case controller_status_t::QP_TIME_LIMIT: return core::QpStatus::kTimeLimit;
    case controller_status_t::QP_INFEASIBLE: return core::QpStatus::kInfeasible;
    case controller_status_t::QP_NUMERICAL_FAILURE: return core::QpStatus::kNumericalFailure;
    default: return core::QpStatus::kNotSetUp;
  }
}

template <class Message>
bool decode_exactly(const lcm::LogEvent& event, Message& message) {
  return message.decode(event.data, 0, event.datalen) == event.datalen;
}

}  // namespace

LogRun read_lcm_log(const std::string& path, const core::World& world, const core::SkillSpec& spec,
                    const LcmChannels& channels) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error(path + ": cannot open as an LCM log (" + std::strerror(errno) + ")");

  LogRun run;
  run.table = make_record_table(spec);
  const int nq = run.table.num_joints;
  const int ny = run.table.num_outputs();

  // The first copy of each state seq (a lock-step simulator re-sends its
  // state unchanged while it waits), each command by its daemon seq, and
  // the statuses in order.
  std::map<std::int64_t, arm_state_t> states;
  std::multimap<std::int64_t, arm_command_t> commands_by_utime;
  std::vector<controller_status_t> statuses;
  // A state the controller could have used: the skill's joint count and
  // plausible numbers (the daemon rejects the rest, and a stray message
  // must not stand in for a real state of the same seq).
  const auto plausible = [nq](const arm_state_t& s) {
    if (s.num_joints != nq) return false;
    for (int j = 0; j < nq; ++j)
      if (!std::isfinite(s.q[j]) || !std::isfinite(s.qd[j]) || std::abs(s.q[j]) > 1e3 || std::abs(s.qd[j]) > 1e3)
        return false;
    return true;
  };
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    ++run.events;
    const std::string& channel = event->channel;
    if (channel == channels.state) {
      arm_state_t s{};
      if (!decode_exactly(*event, s)) {
        ++run.undecodable_events;
        continue;
      }
      if (!plausible(s)) {
        ++run.implausible_states;
        continue;
      }
      if (!states.emplace(s.seq, s).second) ++run.state_republishes;
    } else if (channel == channels.command) {
      arm_command_t c{};
      if (!decode_exactly(*event, c)) {
        ++run.undecodable_events;
        continue;
      }
      // A command and the status of the same daemon step carry the same
      // utime (the step's start); the join below keeps the daemon's own.
      commands_by_utime.emplace(c.utime, c);
    } else if (channel == channels.status) {
      controller_status_t st{};
      if (!decode_exactly(*event, st)) {
        ++run.undecodable_events;
        continue;
      }
      statuses.push_back(st);
    } else {
      ++run.other_channel_events;
    }
  }
  // Each status with the command of its step: same utime, same state answered.
  std::map<std::int64_t, arm_command_t> command_seqs;
  std::vector<const arm_command_t*> step_command(statuses.size(), nullptr);
  for (std::size_t i = 0; i < statuses.size(); ++i) {
    const auto [first, last] = commands_by_utime.equal_range(statuses[i].utime);
    for (auto it = first; it != last; ++it)
      if (it->second.state_seq == statuses[i].state_seq) {
        step_command[i] = &it->second;
        command_seqs.emplace(it->second.seq, it->second);
        break;
      }
  }
  const auto gaps = [](const auto& by_seq) -> std::int64_t {
    if (by_seq.empty()) return 0;
    const std::int64_t span = by_seq.rbegin()->first - by_seq.begin()->first + 1;
    return span - static_cast<std::int64_t>(by_seq.size());
  };
  std::map<std::int64_t, bool> status_seqs;
  for (const controller_status_t& st : statuses) status_seqs.emplace(st.seq, true);
  run.lost_states = gaps(states);
  run.lost_commands = gaps(command_seqs);
  run.lost_statuses = gaps(status_seqs);
  run.states = static_cast<std::int64_t>(states.size());
  run.commands = static_cast<std::int64_t>(command_seqs.size());
  run.statuses = static_cast<std::int64_t>(statuses.size());
  if (run.events == 0) throw std::runtime_error(path + ": holds no LCM event (empty, or not an lcm-logger log)");
  if (statuses.empty()) throw std::runtime_error(path + ": no " + channels.status + " message in the log");
  const controller_status_t& last = statuses.back();
  run.deadline_misses = last.deadline_misses;
  run.states_rejected.assign(std::begin(last.rejected), std::end(last.rejected));

  const int last_step = static_cast<int>(std::lround(spec.duration_s / spec.period_s));
  for (std::size_t i = 0; i < statuses.size(); ++i) {
    const controller_status_t& st = statuses[i];
    const bool controller_step =
        st.mode == controller_status_t::MODE_RUNNING_SKILL || st.mode == controller_status_t::MODE_HOLDING_FINAL_POSE;
    if (step_command[i] == nullptr) continue;  // no command this step (waiting, idle lock-step tick)
    if (st.mode == controller_status_t::MODE_SAFE_HOLD) {
      ++run.safe_hold_steps;
      continue;
    }
    if (!controller_step) continue;
    const int step = static_cast<int>(std::lround(st.skill_time_s / spec.period_s));
    if (step > last_step) {
      ++run.steps_after_skill;
      continue;
    }
    const arm_command_t& c = *step_command[i];
    const auto state = states.find(c.state_seq);
    if (state == states.end()) {  // the recorder lost it
      ++run.steps_without_state;
      continue;
    }
    const arm_state_t& s = state->second;
    if (c.num_joints != nq)
      throw std::runtime_error(path + ": the daemon's command seq " + std::to_string(c.seq) + " has " +
                               std::to_string(c.num_joints) + " joints, the skill " + std::to_string(nq));
    if (st.num_tracked != ny)
      throw std::runtime_error(path + ": status seq " + std::to_string(st.seq) + " tracks " +
                               std::to_string(st.num_tracked) + " outputs, the skill " + std::to_string(ny));

    StepRecord r = make_record(run.table);
    r.step = step;
    r.t_s = st.skill_time_s;
    for (int j = 0; j < nq; ++j) {
      r.q_rad(j) = s.q[j];
      r.qd_radps(j) = s.qd[j];
      r.tau_nm(j) = c.tau[j];
    }
    r.qp_status = qp_status_from_code(st.qp_status);
    r.qp_iterations = st.qp_iterations;
    r.active_set_size = st.active_set_size;
    r.relaxed = (c.flags & arm_command_t::FLAG_QP_RELAXED) != 0;
    r.torque_clipped = (c.flags & arm_command_t::FLAG_TORQUE_CLIPPED) != 0;
    if ((c.flags & arm_command_t::FLAG_FALLBACK) != 0) {
      // The flag does not say which fallback; a QP stopped at a limit hands
      // over its feasible iterate, anything else the shifted plan or hold.
      const bool at_limit = r.qp_status == core::QpStatus::kIterationLimit || r.qp_status == core::QpStatus::kTimeLimit;
      r.fallback = at_limit ? core::MpcFallback::kFeasibleIterate : core::MpcFallback::kShiftedPlan;
    }
    r.total_us = st.step_time_us;
    run.table.rows.push_back(std::move(r));
  }
  if (run.table.rows.empty())
    throw std::runtime_error(path + ": no controller step of the skill in the log (" + std::to_string(run.statuses) +
                             " statuses, " + std::to_string(run.commands) + " commands, " + std::to_string(run.states) +
                             " states)");
  fill_true_outputs(world, spec, run.table);
  fill_gp_statistics(spec, run.table);
  run.missing_fields = {"max_slack", "fallback kind (only its flag is sent)", "gp_read_us", "condense_us", "qp_us"};
  return run;
}

}  // namespace gpmpc::experiment
