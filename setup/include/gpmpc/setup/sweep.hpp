// A sweep: one base configuration and axes to vary, expanded into one
// experiment run per combination of the axes' values (their Cartesian
// product, the first axis varying slowest). Start-up code, like the
// configuration it builds on: reading a sweep reads files and throws.
//
// The sweep file's schema (sweep_version = 1) is in config/sweeps/README.md:
//
//     sweep_version = 1
//     [sweep]
//     name = "lasa-all"                     # default: the file's stem
//     base = "../lasa-gshape.toml"          # a configuration file, or "builtin:<skill>"
//     [set.demonstrations]                  # optional: the same for every run
//     alignment = "normalised"
//     [[axis]]
//     key = "demonstrations.lasa_shape"     # a configuration key, dotted
//     every_lasa_shape = true               # instead of values = [...]
//     [[axis]]
//     name = "observer"                     # the column and id name; default: the key's last part
//     key = "demonstrations.observer"
//     values = [true, false]
//
// Every run's configuration is the base with the run's values written into
// it, read by the configuration's own reader; the files the base names
// relative to its folder (a demonstration file, an arm file, the bus key's
// file) are made absolute. A value the configuration would refuse is an
// error of the sweep, naming the sweep file's line and the axis. A run
// whose configuration is well formed but names a file this machine does
// not have (a demonstration or arm file) is planned all the same, with the
// reason it will fail: the file may exist where the run executes.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace gpmpc::setup {

inline constexpr int kSweepVersion = 1;

// SweepRun::experiment of a run that gpmpc-experiment runs without a
// subcommand (`gpmpc-experiment --config FILE`): a skill of one's own.
inline constexpr const char* kOwnConfigExperiment = "config";

struct SweepAxis {
  std::string name;                 // column and run-id name
  std::string key;                  // the configuration key it sets, dotted
  std::vector<std::string> labels;  // one per value, as the run ids and tables show it
  int line = 0;                     // where the axis starts in the sweep file
};

struct SweepRun {
  std::string id;  // stable: the axes' names and labels, "name-label+…"; also its folder name
  std::vector<std::pair<std::string, std::string>> axis_labels;  // (axis name, label), in axis order
  std::string config_toml;                                       // the run's configuration, a complete file
  // How gpmpc-experiment runs it: a planar base's name or "lasa" (its
  // subcommand), or kOwnConfigExperiment (no subcommand: the bases
  // "demonstrations" and "joint-waypoints").
  std::string experiment;
  std::string problem;  // non-empty: why the run will fail here (a file it reads is missing)
};

struct Sweep {
  std::filesystem::path file;  // the sweep file as given
  std::string name;
  std::string base;  // as written: a file (relative to the sweep file) or "builtin:<skill>"
  std::vector<SweepAxis> axes;
  std::vector<SweepRun> runs;
};

// Reads and expands a sweep file; throws ConfigError ("file:line: key:
// problem"), also for a run whose configuration the configuration's reader
// refuses, and for two runs with the same id.
Sweep load_sweep(const std::filesystem::path& file);

// A label as a run id writes it: letters, digits and ".-_" are kept, any
// other character becomes '_' (ids are folder names that shells, rsync and
// GNU parallel pass unquoted); '-' joins an axis' name and label, '+' the
// axes.
std::string sweep_label_for_id(const std::string& label);

}  // namespace gpmpc::setup
