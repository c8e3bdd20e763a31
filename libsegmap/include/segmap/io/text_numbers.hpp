#pragma once
// The numbers of a line of a text file (poses, calibration, times, trajectories), read strictly.

#include <string>
#include <vector>

namespace segmap::io {

/// Every whitespace-separated number of `text` into `out` (cleared first). false on a token that is
/// not a whole number (strtod must consume it entirely, no ERANGE), which is then in `bad_token`.
bool parse_numbers(const std::string& text, std::vector<double>& out, std::string& bad_token);

}  // namespace segmap::io
