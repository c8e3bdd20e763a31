#include "segmap/io/text_numbers.hpp"

#include <cerrno>
#include <cstdlib>
#include <sstream>

namespace segmap::io {

bool parse_numbers(const std::string& text, std::vector<double>& out, std::string& bad_token) {
  out.clear();
  std::istringstream is(text);
  std::string tok;
  while (is >> tok) {
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || errno == ERANGE) {
      bad_token = tok;
      return false;
    }
    out.push_back(x);
  }
  return true;
}

}  // namespace segmap::io
