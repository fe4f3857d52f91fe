#pragma once
// "Did you mean …": the names closest to a mistyped one, for error messages that name a link,
// joint or segment that does not exist. Closeness is the edit distance (insertions, deletions,
// substitutions), compared case-insensitively.

#include <algorithm>
#include <cctype>
#include <string>
#include <utility>
#include <vector>

namespace retarget {

/// Levenshtein distance between a and b, ignoring case.
inline std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// Up to `count` candidates nearest to `name`, nearest first (ties in the candidates' order),
/// as "a, b, c"; empty when there are no candidates.
inline std::string nearestNames(const std::string& name, const std::vector<std::string>& candidates,
                                std::size_t count = 3) {
  std::vector<std::pair<std::size_t, std::size_t>> ranked;  // (distance, index)
  for (std::size_t i = 0; i < candidates.size(); ++i)
    ranked.emplace_back(editDistance(name, candidates[i]), i);
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::string out;
  for (std::size_t k = 0; k < ranked.size() && k < count; ++k)
    out += (k ? ", " : "") + candidates[ranked[k].second];
  return out;
}

}  // namespace retarget
