// Text helpers shared by the configuration's writer and its warnings.
#pragma once

#include <string>

namespace gpmpc::setup {

// The shortest text that reads back as the same double; TOML's inf and
// nan; always a TOML float (with a '.' or an exponent).
std::string format_double(double v);

}  // namespace gpmpc::setup
