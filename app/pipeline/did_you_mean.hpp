// "Did you mean ...?" for a mistyped name (a subcommand, an option, a scene field): the known
// name nearest in edit distance, when it is near enough to be the likely intent.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

namespace artrack::app {

// Optimal string alignment distance: insertions, deletions, substitutions and transpositions
// of neighbours each cost 1 ("overlya" is one transposition from "overlay", as a typing slip
// is; plain Levenshtein counts it as two and would push it past the cut-off).
inline int edit_distance(const std::string& a, const std::string& b) {
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1));
  for (size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

// The candidate nearest to `typed`, or "" when none is within a third of the longer name
// (at least 1, at most 3 edits): a wild guess is worse than none.
inline std::string nearest_name(const std::string& typed, const std::vector<std::string>& known) {
  std::string best;
  int best_distance = 1 << 30;
  for (const std::string& k : known) {
    const int d = edit_distance(typed, k);
    const int limit =
        std::clamp(static_cast<int>(std::max(typed.size(), k.size()) / 3), 1, 3);
    if (d <= limit && d < best_distance) {
      best = k;
      best_distance = d;
    }
  }
  return best;
}

// "; did you mean X?" (quoted as `quote` wraps it), or "" when nothing is near.
inline std::string did_you_mean(const std::string& typed, const std::vector<std::string>& known,
                                const std::string& quote = "") {
  const std::string near = nearest_name(typed, known);
  return near.empty() ? "" : "; did you mean " + quote + near + quote + "?";
}

}  // namespace artrack::app
