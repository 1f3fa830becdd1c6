// A scripted stand-in for the controller in multi-process tests of
// gpmpc-sim: answers each new ARM_STATE with an ARM_COMMAND whose torque is
// a fixed function of that state (so lock-step runs are reproducible), for
// the first N states, then exits, going quiet as a stopped daemon would (its
// exit tells a script that the last answer is out).
//
// Usage: sim_command_responder URL ANSWERS RUN_S
//   ANSWERS  states to answer, then exit (-1: all)
//   RUN_S    exit after this many wall seconds, or after 1 s without a state
// Prints "answered: N" and "last_answered_seq: S" on exit.
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gpmpc/arm_command_t.hpp>
#include <gpmpc/arm_state_t.hpp>
#include <lcm/lcm-cpp.hpp>

namespace {

double monotonic_s() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct Responder {
  lcm::LCM* lcm = nullptr;
  long answers_left = -1;
  std::int64_t answered = 0;
  std::int64_t last_answered_seq = -1;
  std::int64_t commands_sent = 0;
  std::int64_t session_id = 0;  // a controller session of its own, for the arm's lease
  double last_state_s = 0.0;
  std::array<std::uint8_t, 512> buffer{};
};

void on_state(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/, Responder* r) {
  gpmpc::arm_state_t state;
  if (state.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
  r->last_state_s = monotonic_s();
  if (state.seq <= r->last_answered_seq || r->answers_left == 0) return;
  gpmpc::arm_command_t command{};
  command.utime = static_cast<std::int64_t>(monotonic_s() * 1e6);
  command.seq = r->commands_sent++;
  command.state_seq = state.seq;
  command.state_utime = state.utime;
  command.session_id = r->session_id;
  command.state_session_id = state.session_id;  // the arm obeys answers to its own session only
  command.num_joints = state.num_joints;
  // A stiff PD toward 0.5 rad on every joint: deterministic in the state.
  for (int i = 0; i < state.num_joints && i < 8; ++i) command.tau[i] = 20.0 * (0.5 - state.q[i]) - 3.0 * state.qd[i];
  command.mode = 2;
  const int size = command.encode(r->buffer.data(), 0, static_cast<int>(r->buffer.size()));
  r->lcm->publish("ARM_COMMAND", r->buffer.data(), static_cast<unsigned int>(size));
  r->last_answered_seq = state.seq;
  ++r->answered;
  if (r->answers_left > 0) --r->answers_left;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: sim_command_responder URL ANSWERS RUN_S\n");
    return 2;
  }
  lcm::LCM lcm(argv[1]);
  if (!lcm.good()) {
    std::fprintf(stderr, "sim_command_responder: LCM did not start on %s\n", argv[1]);
    return 1;
  }
  Responder r;
  r.lcm = &lcm;
  r.answers_left = std::strtol(argv[2], nullptr, 10);
  r.session_id = 0x5e55'0000'0000LL + static_cast<std::int64_t>(getpid());
  const double run_s = std::strtod(argv[3], nullptr);
  lcm.subscribeFunction("ARM_STATE", &on_state, &r);

  const double start_s = monotonic_s();
  r.last_state_s = start_s;
  for (;;) {
    const double now = monotonic_s();
    if (r.answers_left == 0 || now - start_s > run_s || now - r.last_state_s > 1.0) break;
    pollfd fd{lcm.getFileno(), POLLIN, 0};
    if (poll(&fd, 1, 20) > 0 && (fd.revents & POLLIN) != 0) lcm.handle();
  }
  std::printf("answered: %lld\nlast_answered_seq: %lld\n", static_cast<long long>(r.answered),
              static_cast<long long>(r.last_answered_seq));
  return 0;
}
