// The record table of a daemon + simulator run, read back from an
// lcm-logger log of its ARM_STATE, ARM_COMMAND and CONTROLLER_STATUS
// channels, so that the run gets the same metrics, CSV and plots as the
// in-process runner (closed_loop.hpp).
//
// One row per controller step of the daemon (status mode "running skill"
// or "holding final pose" with a command published in the same step), in
// the order the daemon took them, up to the skill's duration:
// - q, q̇: the logged state the step answered (the command's state_seq;
//   states of another joint count or with non-finite values are skipped);
// - τ: the command's torque (what the controller decided; the simulator
//   may still saturate it, as the in-process integrator does);
// - t_s: the daemon's skill time, step = round(t_s / Δt);
// - QP status, iterations, active-set size, relaxed, fallback and
//   torque-clipped flags: from the status and the command;
// - total_us: the daemon's compute time of the step (state in to command
//   out, encoding included).
// The protocol does not carry the QP's largest slack, the kind of fallback
// or the split of the step time; LogRun says which fields are missing.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gpmpc/core/skill/skill_spec.hpp"
#include "gpmpc/core/skill/world.hpp"
#include "gpmpc/lcm/protocol.hpp"
#include "gpmpc/experiment/records.hpp"

namespace gpmpc::experiment {

struct LcmChannels {
  std::string state = protocol::kStateChannel;
  std::string command = protocol::kCommandChannel;
  std::string status = protocol::kStatusChannel;
};

struct LogRun {
  RecordTable table;
  // What the log held and what was dropped on the way to the table.
  std::int64_t events = 0;
  std::int64_t states = 0;  // distinct state seqs
  std::int64_t state_republishes = 0;
  std::int64_t commands = 0;  // distinct seqs of the daemon's commands (joined to a status)
  std::int64_t statuses = 0;
  std::int64_t safe_hold_steps = 0;  // daemon steps in safe hold during the skill
  std::int64_t steps_after_skill = 0;
  // Gaps in the seq of each channel between its first and last message:
  // messages the recorder lost (UDP drops them when it falls behind).
  std::int64_t lost_states = 0, lost_commands = 0, lost_statuses = 0;
  std::int64_t steps_without_state = 0;  // controller steps left out: their state was lost
  std::int64_t undecodable_events = 0;
  std::int64_t implausible_states = 0;  // decoded, but not the skill's joint count or not finite

  std::int64_t other_channel_events = 0;
  // The daemon's last status: its counters at the end of the run.
  std::int64_t deadline_misses = 0;
  std::vector<std::int64_t> states_rejected;  // controller_status_t::rejected[]
  // Record fields the protocol does not carry (left at their defaults).
  std::vector<std::string> missing_fields;
};

// Reads an lcm-logger log. Throws std::runtime_error naming the file when it
// cannot be read, when it holds no usable controller step, or when its
// messages do not fit the skill (joint or output count). Steps whose state
// or command the recorder lost are left out and counted.
// The world's true arm gives the task-space outputs (fill_true_outputs).
LogRun read_lcm_log(const std::string& path, const core::World& world, const core::SkillSpec& spec,
                    const LcmChannels& channels = {});

}  // namespace gpmpc::experiment
