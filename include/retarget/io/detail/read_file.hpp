#pragma once
// The whole of a text file, for the readers that parse from memory (MVNX, BVH, mapping files).

#include <cstdio>
#include <string>

#include "retarget/core/error.hpp"

namespace retarget::detail {

inline std::string readTextFile(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path + ": cannot open");
  std::string text;
  char buffer[1 << 16];
  for (std::size_t got; (got = std::fread(buffer, 1, sizeof buffer, f)) > 0;)
    text.append(buffer, got);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(path + ": read error");
  return text;
}

}  // namespace retarget::detail
