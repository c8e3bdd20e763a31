#pragma once
// The one escaper of text echoed from an input (a token, key, topic or frame name) into a message.

#include <cstddef>
#include <string>

namespace segmap {

/// `s` as it may appear inside a one-line message: control and non-ASCII bytes escaped (\n, \t, \xNN),
/// cut to `max` bytes with "...".
std::string printable(const std::string& s, std::size_t max = 80);

}  // namespace segmap
