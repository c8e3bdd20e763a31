#include "segmap/common/printable.hpp"

namespace segmap {

std::string printable(const std::string& s, std::size_t max) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (const char ch : s) {
    if (out.size() >= max) return out + "...";
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n') out += "\\n";
    else if (c == '\t') out += "\\t";
    else if (c < 0x20 || c >= 0x7f) out += std::string("\\x") + hex[c >> 4] + hex[c & 15];
    else out += ch;
  }
  return out;
}

}  // namespace segmap
