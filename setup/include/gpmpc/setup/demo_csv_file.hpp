// The demonstration CSV that gpmpc-record writes, in the format of
// setup/include/gpmpc/setup/demonstration_readers.hpp: comment lines
// naming the channel and the date, the header `demo,time_s,q1..qn` once
// (with the first demonstration, which fixes n), then per demonstration a
// comment naming its arm session and one row per sample: the index, the
// time from its first sample's utime (s, exact to the µs), and the joint
// positions (rad, %.17g, as the simulator's log writes them). Each
// demonstration is appended and flushed as a whole, so a crash loses at
// most the one in progress.
#pragma once

#include <cstdio>
#include <string>

#include "gpmpc/setup/demo_segmenter.hpp"

namespace gpmpc::setup {

class DemoCsvFile {
 public:
  // Creates the file, or with overwrite truncates an existing one, and
  // writes the opening comments. Throws std::runtime_error naming the file
  // when it exists (without overwrite) or cannot be written.
  DemoCsvFile(const std::string& path, const std::string& channel, const std::string& date, bool overwrite);
  ~DemoCsvFile();
  DemoCsvFile(const DemoCsvFile&) = delete;
  DemoCsvFile& operator=(const DemoCsvFile&) = delete;

  // Appends a kept demonstration as the next index, flushed; returns that
  // index. Throws std::runtime_error when its joint count is not the
  // file's (the header's) or the write fails.
  int append(const Demonstration& demo);

  int demos_written() const { return demos_; }
  long rows_written() const { return rows_; }
  int num_joints() const { return num_joints_; }  // 0 before the first demonstration
  const std::string& path() const { return path_; }

 private:
  void check(bool ok, const std::string& what) const;

  std::string path_;
  std::FILE* file_ = nullptr;
  int num_joints_ = 0;
  int demos_ = 0;
  long rows_ = 0;
};

}  // namespace gpmpc::setup
