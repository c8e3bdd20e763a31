// io/binary.hpp: the byte writer and reader every binary format uses, and FNV-1a 64.
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>

#include "segmap/common/error.hpp"
#include "segmap/io/binary.hpp"

using namespace segmap;

TEST_CASE("ByteReader reads back what append_bytes and append_string wrote", "[io][binary]") {
  std::string s;
  io::append_bytes(s, std::uint32_t{7});
  io::append_bytes(s, -2.5);
  io::append_string(s, "eigen");
  io::append_bytes(s, std::int16_t{-3});
  REQUIRE(s.size() == 4 + 8 + 4 + 5 + 2);
  io::ByteReader r(s, "x.map", "map file");
  CHECK(r.get<std::uint32_t>("a") == 7u);
  CHECK(r.get<double>("b") == -2.5);
  CHECK(r.get_string("c") == "eigen");
  CHECK(r.left() == 2);
  CHECK(r.get<std::int16_t>("d") == -3);
  CHECK(r.left() == 0);
}

TEST_CASE("ByteReader: running out of bytes names the file, the kind and the field", "[io][binary]") {
  std::string s;
  io::append_bytes(s, std::uint32_t{1});
  io::append_bytes(s, std::uint16_t{2});
  io::ByteReader r(s, "dir/x.map", "map file");
  r.get<std::uint32_t>("the version");
  CHECK_THROWS_WITH(r.get<std::uint32_t>("segment 3 of 9"),
                    "dir/x.map: truncated map file: 6 bytes, ends inside segment 3 of 9");
  CHECK(r.offset() == 4);  // nothing consumed by the failed read
  std::uint8_t buf[4];
  CHECK_THROWS_AS(r.copy(buf, 3, "points"), InputError);
  CHECK_THROWS_AS(r.skip(3, "points"), InputError);
  r.skip(2, "points");
  CHECK(r.left() == 0);
  r.copy(nullptr, 0, "nothing");  // a zero-length copy needs no destination
}

TEST_CASE("ByteReader: a string longer than its limit is corrupt, one past the end truncated", "[io][binary]") {
  std::string s;
  io::append_bytes(s, std::uint32_t{100});
  s += "short";
  {
    io::ByteReader r(s, "f.scd", "Scan Context database");
    CHECK_THROWS_WITH(r.get_string("the producer", 50), "f.scd: corrupt Scan Context database: the producer of 100 bytes");
  }
  io::ByteReader r(s, "f.scd", "Scan Context database");
  CHECK_THROWS_WITH(r.get_string("the producer"), Catch::Contains("truncated Scan Context database") &&
                                                      Catch::Contains("ends inside the producer"));
  CHECK(std::string(r.corrupt("x").what()) == "f.scd: corrupt Scan Context database: x");
}

TEST_CASE("fnv1a64 against its definition, and continued hashing equals one pass", "[io][binary]") {
  const std::string text = "segmap map file";
  // The definition, written out: offset basis, then per byte xor and multiply by the FNV prime.
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  CHECK(io::fnv1a64(text.data(), text.size()) == h);
  CHECK(io::fnv1a64("", 0) == 14695981039346656037ull);
  CHECK(io::fnv1a64("a", 1) == 0xaf63dc4c8601ec8cull);  // the published test vector of FNV-1a 64 for "a"
  const std::uint64_t first = io::fnv1a64(text.data(), 6);
  CHECK(io::fnv1a64(text.data() + 6, text.size() - 6, first) == h);
}
