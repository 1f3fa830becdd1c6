// Writing the demonstration CSV (demo_csv_file.hpp).
#include "gpmpc/setup/demo_csv_file.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace gpmpc::setup {

DemoCsvFile::DemoCsvFile(const std::string& path, const std::string& channel, const std::string& date, bool overwrite)
    : path_(path) {
  // "x": fails if the file exists, so nothing is overwritten by accident.
  file_ = std::fopen(path.c_str(), overwrite ? "w" : "wx");
  if (file_ == nullptr) {
    const int error = errno;
    if (error == EEXIST) throw std::runtime_error(path + ": exists; give --force to overwrite it");
    throw std::runtime_error(path + ": cannot create: " + std::strerror(error));
  }
  std::fprintf(file_, "# Demonstrations recorded by gpmpc-record from channel %s, started %s\n", channel.c_str(),
               date.c_str());
  std::fprintf(file_, "# Coordinates: joint positions q1..qn, rad; time_s from each demo's first state's utime\n");
  check(std::fflush(file_) == 0, "cannot write");
}

DemoCsvFile::~DemoCsvFile() {
  if (file_ != nullptr) std::fclose(file_);
}

void DemoCsvFile::check(bool ok, const std::string& what) const {
  if (!ok) throw std::runtime_error(path_ + ": " + what + ": " + std::strerror(errno));
}

int DemoCsvFile::append(const Demonstration& demo) {
  if (num_joints_ == 0) {
    num_joints_ = demo.num_joints;
    std::fprintf(file_, "demo,time_s");
    for (int j = 1; j <= num_joints_; ++j) std::fprintf(file_, ",q%d", j);
    std::fprintf(file_, "\n");
  } else if (demo.num_joints != num_joints_) {
    throw std::runtime_error(path_ + ": a demonstration of " + std::to_string(demo.num_joints) +
                             " joints cannot go into a file of " + std::to_string(num_joints_) + " joints");
  }
  const int index = demos_;
  std::fprintf(file_, "# demo %d: arm session %lld, seq %lld..%lld, ended by %s\n", index,
               static_cast<long long>(demo.session_id), static_cast<long long>(demo.samples.front().seq),
               static_cast<long long>(demo.samples.back().seq), to_string(demo.end));
  const std::int64_t t0 = demo.samples.front().utime;
  for (const DemoSample& s : demo.samples) {
    // utime is whole µs: six decimals give the time exactly.
    const std::int64_t dt = s.utime - t0;
    std::fprintf(file_, "%d,%lld.%06lld", index, static_cast<long long>(dt / 1000000),
                 static_cast<long long>(dt % 1000000));
    for (int j = 0; j < num_joints_; ++j) std::fprintf(file_, ",%.17g", s.q[static_cast<std::size_t>(j)]);
    std::fprintf(file_, "\n");
  }
  check(std::fflush(file_) == 0 && !std::ferror(file_), "cannot write");
  ++demos_;
  rows_ += static_cast<long>(demo.samples.size());
  return index;
}

}  // namespace gpmpc::setup
