// A small synthetic demonstration CSV (the format of gpmpc/setup/demonstration_readers.hpp): two
// demos of a figure in two coordinates, rows interleaved. Made up here;
// nothing comes from a dataset.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>

namespace gpmpc::fuzz {

inline std::string synthetic_demonstrations_csv() {
  std::string text = "# synthetic demonstrations\ndemo,time_s,x,y\n";
  for (int k = 0; k < 6; ++k)
    for (int demo = 0; demo < 2; ++demo) {
      char row[96];
      const double t = 0.1 * k;
      std::snprintf(row, sizeof row, "%d,%.2f,%.3f,%.3f\n", demo, t, -40.0 + 8.0 * k + demo, 10.0 * std::sin(t) - demo);
      text += row;
    }
  return text;
}

}  // namespace gpmpc::fuzz
