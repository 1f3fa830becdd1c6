#include "gpmpc/experiment/records.hpp"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "gpmpc/core/gp/time_gp.hpp"
#include "gpmpc/core/model/planar_two_link_arm.hpp"
#include "gpmpc/core/model/serial_arm.hpp"

namespace gpmpc::experiment {
namespace {

std::runtime_error csv_error(const std::string& what) { return std::runtime_error("record CSV: " + what); }

// The output vectors of a row, in CSV column order.
struct OutputColumn {
  const char* prefix;
  Eigen::VectorXd StepRecord::*field;
};
const OutputColumn kOutputColumns[] = {
    {"y_", &StepRecord::y},
    {"yd_", &StepRecord::yd},
    {"ref_", &StepRecord::y_ref},
    {"ref_rate_", &StepRecord::yd_ref},
    {"gp_mean_", &StepRecord::gp_mean},
    {"gp_std_", &StepRecord::gp_std},
    {"gp_vel_mean_", &StepRecord::gp_velocity_mean},
};
struct JointColumn {
  const char* prefix;
  const char* unit;
  Eigen::VectorXd StepRecord::*field;
};
const JointColumn kJointColumns[] = {
    {"q", "_rad", &StepRecord::q_rad}, {"qd", "_radps", &StepRecord::qd_radps}, {"tau", "_nm", &StepRecord::tau_nm}};
const char* const kTrailingColumns[] = {"qp_status",   "qp_iterations", "active_set_size", "relaxed",
                                        "max_slack",   "fallback",      "torque_clipped",  "gp_read_us",
                                        "condense_us", "qp_us",         "total_us"};

template <class Enum>
Enum parse_enum(const std::string& text, std::initializer_list<Enum> values, const char* what) {
  for (Enum v : values)
    if (text == core::to_string(v)) return v;
  throw csv_error(std::string("unknown ") + what + " '" + text + "'");
}

template <int Nq>
void task_outputs(const core::SerialArm<Nq>& arm, const std::vector<int>& rows, StepRecord& r) {
  core::ToolKinematics<Nq> k;
  arm.tool_kinematics(r.q_rad, r.qd_radps, k);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    r.y(static_cast<Eigen::Index>(i)) = k.position_m(rows[i]);
    r.yd(static_cast<Eigen::Index>(i)) = k.velocity_mps(rows[i]);
  }
}

void task_outputs(const core::PlanarTwoLinkArm& arm, const std::vector<int>& rows, StepRecord& r) {
  core::ToolKinematics<2> k;
  arm.tool_kinematics(r.q_rad, r.qd_radps, k);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    r.y(static_cast<Eigen::Index>(i)) = k.position_m(rows[i]);
    r.yd(static_cast<Eigen::Index>(i)) = k.velocity_mps(rows[i]);
  }
}

}  // namespace

RecordTable make_record_table(const core::SkillSpec& spec) {
  RecordTable table;
  table.num_joints = core::joint_count(spec.model);
  for (const auto& o : spec.outputs) table.output_names.push_back(o.name);
  return table;
}

StepRecord make_record(const RecordTable& table) {
  StepRecord r;
  for (const auto& c : kJointColumns) (r.*c.field).setZero(table.num_joints);
  for (const auto& c : kOutputColumns) (r.*c.field).setZero(table.num_outputs());
  return r;
}

void fill_true_outputs(const core::World& world, const core::SkillSpec& spec, RecordTable& table) {
  if (spec.space == core::TrackingSpace::kJoint) {
    for (auto& r : table.rows) {
      r.y = r.q_rad;
      r.yd = r.qd_radps;
    }
    return;
  }
  if (world.arm == core::ArmKind::kPlanar2) {
    const core::PlanarTwoLinkArm arm(world.planar);
    for (auto& r : table.rows) task_outputs(arm, spec.task_rows, r);
  } else if (world.arm == core::ArmKind::kWam4) {
    const core::SerialArm<core::kWam4Joints> arm(core::wam4_parameters(world.wam4));
    for (auto& r : table.rows) task_outputs(arm, spec.task_rows, r);
  } else {
    core::with_serial_arm(world.chain, [&](const auto& arm) {
      for (auto& r : table.rows) task_outputs(arm, spec.task_rows, r);
    });
  }
}

void fill_gp_statistics(const core::SkillSpec& spec, RecordTable& table) {
  for (std::size_t i = 0; i < spec.outputs.size(); ++i) {
    const core::TimeGp gp(spec.outputs[i].gp, spec.outputs[i].training);
    const auto idx = static_cast<Eigen::Index>(i);
    for (auto& r : table.rows) {
      r.gp_mean(idx) = gp.mean(r.t_s);
      r.gp_std(idx) = std::sqrt(std::max(0.0, gp.variance(r.t_s)));
      r.gp_velocity_mean(idx) = gp.velocity_mean(r.t_s);
    }
  }
}

void write_csv(const RecordTable& table, std::ostream& out) {
  const int nq = table.num_joints, ny = table.num_outputs();
  out << "step,t_s";
  for (const auto& c : kJointColumns)
    for (int j = 1; j <= nq; ++j) out << ',' << c.prefix << j << c.unit;
  for (const auto& c : kOutputColumns)
    for (const auto& name : table.output_names) out << ',' << c.prefix << name;
  for (const char* c : kTrailingColumns) out << ',' << c;
  out << '\n';
  out << std::setprecision(10);
  for (const StepRecord& r : table.rows) {
    out << r.step << ',' << r.t_s;
    for (const auto& c : kJointColumns) {
      const Eigen::VectorXd& v = r.*c.field;
      if (v.size() != nq) throw csv_error("row " + std::to_string(r.step) + ": " + c.prefix + " has the wrong size");
      for (int j = 0; j < nq; ++j) out << ',' << v(j);
    }
    for (const auto& c : kOutputColumns) {
      const Eigen::VectorXd& v = r.*c.field;
      if (v.size() != ny) throw csv_error("row " + std::to_string(r.step) + ": " + c.prefix + " has the wrong size");
      for (int i = 0; i < ny; ++i) out << ',' << v(i);
    }
    out << ',' << core::to_string(r.qp_status) << ',' << r.qp_iterations << ',' << r.active_set_size << ','
        << (r.relaxed ? 1 : 0) << ',' << r.max_slack << ',' << core::to_string(r.fallback) << ','
        << (r.torque_clipped ? 1 : 0) << ',' << r.gp_read_us << ',' << r.condense_us << ',' << r.qp_us << ','
        << r.total_us << '\n';
  }
}

void write_csv(const RecordTable& table, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  write_csv(table, out);
  if (!out) throw std::runtime_error("error while writing " + path);
}

RecordTable read_csv(std::istream& in) {
  const auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
  };
  std::string line;
  if (!std::getline(in, line)) throw csv_error("empty file");
  const std::vector<std::string> header = split(line);
  RecordTable table;
  // Shape from the header: q<j>_rad columns give the joints, y_<name> the outputs.
  for (const auto& h : header) {
    if (h.size() > 5 && h[0] == 'q' && h.compare(h.size() - 4, 4, "_rad") == 0 &&
        h.find_first_not_of("0123456789", 1) == h.size() - 4)
      ++table.num_joints;
    if (h.rfind("y_", 0) == 0) table.output_names.push_back(h.substr(2));
  }
  if (table.num_joints == 0 || table.output_names.empty()) throw csv_error("header names no joints or no outputs");
  // The header must be exactly what write_csv() writes for that shape.
  std::ostringstream expected;
  write_csv(table, expected);
  std::string expected_header = expected.str();
  expected_header.pop_back();
  if (line != expected_header) throw csv_error("unexpected header; expected\n  " + expected_header);

  const int nq = table.num_joints, ny = table.num_outputs();
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    const std::vector<std::string> cells = split(line);
    if (cells.size() != header.size())
      throw csv_error("line " + std::to_string(line_number) + " has " + std::to_string(cells.size()) +
                      " cells, the header " + std::to_string(header.size()));
    std::size_t c = 0;
    const auto number = [&]() {
      const std::string& text = cells[c++];
      try {
        std::size_t used = 0;
        const double v = std::stod(text, &used);
        if (used != text.size()) throw std::invalid_argument(text);
        return v;
      } catch (const std::exception&) {
        throw csv_error("line " + std::to_string(line_number) + ", column " + header[c - 1] + ": not a number '" +
                        text + "'");
      }
    };
    StepRecord r = make_record(table);
    r.step = static_cast<int>(number());
    r.t_s = number();
    for (const auto& col : kJointColumns)
      for (int j = 0; j < nq; ++j) (r.*col.field)(j) = number();
    for (const auto& col : kOutputColumns)
      for (int i = 0; i < ny; ++i) (r.*col.field)(i) = number();
    r.qp_status =
        parse_enum(cells[c++],
                   {core::QpStatus::kOptimal, core::QpStatus::kIterationLimit, core::QpStatus::kTimeLimit,
                    core::QpStatus::kInfeasible, core::QpStatus::kNumericalFailure, core::QpStatus::kNotSetUp},
                   "QP status");
    r.qp_iterations = static_cast<int>(number());
    r.active_set_size = static_cast<int>(number());
    r.relaxed = number() != 0.0;
    r.max_slack = number();
    r.fallback = parse_enum(cells[c++],
                            {core::MpcFallback::kNone, core::MpcFallback::kFeasibleIterate,
                             core::MpcFallback::kShiftedPlan, core::MpcFallback::kHold},
                            "fallback");
    r.torque_clipped = number() != 0.0;
    r.gp_read_us = number();
    r.condense_us = number();
    r.qp_us = number();
    r.total_us = number();
    table.rows.push_back(std::move(r));
  }
  return table;
}

RecordTable read_csv_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  return read_csv(in);
}

}  // namespace gpmpc::experiment
