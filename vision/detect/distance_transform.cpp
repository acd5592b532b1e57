#include "vision/detect/distance_transform.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/parallel.hpp"

namespace stevedore {

cv::Mat1f DistanceToBackground(const cv::Mat1b& binary) {
  const int rows = binary.rows, cols = binary.cols;
  cv::Mat1f out(rows, cols);
  if (binary.empty()) return out;
  // Exact squared distances are separable (Felzenszwalb and Huttenlocher 2012): per column the
  // distance g to the nearest zero of the column, then per row the lower envelope of the
  // parabolas (q - p)^2 + g(p)^2. Integers throughout (a square < 2^24 is exact in a float,
  // whose sqrt is correctly rounded): the exact distances, however the work is split. The column
  // pass runs down and up whole rows of a column stripe (contiguous, not one column at a
  // time), its squares as integers in the output's own memory (no second full-size image:
  // its page faults cost more than the pass); no zero in the column = kNone.
  constexpr int kNone = -1;
  cv::Mat1i g(rows, cols, reinterpret_cast<int*>(out.data));
  static_assert(sizeof(int) == sizeof(float));
  const int nstripes = std::clamp(cols / 64, 1, 8);
  ParallelTasks(static_cast<size_t>(nstripes), 0, [&](size_t t) {
    const int c0 = static_cast<int>(cols * t / nstripes) & ~15;  // whole cache lines
    const int c1 = t + 1 == static_cast<size_t>(nstripes)
                       ? cols
                       : static_cast<int>(cols * (t + 1) / nstripes) & ~15;
    if (c1 <= c0) return;
    const int far = 2 * rows;  // farther than any zero of the column
    std::vector<int> below(static_cast<size_t>(c1 - c0), far);
    for (int r = 0; r < rows; ++r) {  // down: the distance to the nearest zero above
      const uint8_t* b = binary[r];
      const int* up = r > 0 ? g[r - 1] : below.data() - c0;  // above row 0: far
      int* cur = g[r];
      for (int c = c0; c < c1; ++c) cur[c] = b[c] ? std::min(far, up[c] + 1) : 0;
    }
    for (int r = rows - 1; r >= 0; --r) {  // up: and below; then the square
      int* cur = g[r];
      int* d = below.data() - c0;
      for (int c = c0; c < c1; ++c) {
        const int v = std::min(cur[c], d[c] + 1);
        d[c] = v;
        cur[c] = v < rows ? v * v : kNone;
      }
    }
  });
  // Without a zero pixel OpenCV's value is that of its "infinite" column distance, and from
  // 2^24 on the squares are no longer exact in a float: rare enough to hand over. A column
  // with a zero has one in every row of g.
  if (std::none_of(g[0], g[0] + cols, [](int v) { return v != kNone; }) ||
      static_cast<int64_t>(rows) * rows + static_cast<int64_t>(cols) * cols >= (int64_t{1} << 24)) {
    cv::distanceTransform(binary, out, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    return out;
  }
  // The row pass. A pixel p of the row with g(p) <= 1 (a zero, or next to one in its column)
  // is nearer to every pixel on one side of it than any column beyond it on the other side,
  // so the row falls apart into the runs between such pixels, each with the two that bound
  // it; columns without a zero (kNone) are never the nearest while the image has a zero.
  // Parabola k of the envelope is the lowest from num / den on (k = 0: from -infinity),
  // compared by cross-multiplication in 64-bit integers: exact.
  const int nbands = std::clamp(rows / 32, 1, 8);
  ParallelTasks(static_cast<size_t>(nbands), 0, [&](size_t t) {
    const int r0 = static_cast<int>(rows * t / nbands);
    const int r1 = static_cast<int>(rows * (t + 1) / nbands);
    struct Parabola {
      int p = 0;
      int64_t h = 0, num = 0, den = 1;  ///< h = g(p)^2 + p^2
    };
    std::vector<int> row(static_cast<size_t>(cols));
    std::vector<Parabola> env(static_cast<size_t>(cols));
    for (int r = r0; r < r1; ++r) {
      std::copy(g[r], g[r] + cols, row.begin());  // the output row overwrites g's
      const int* f = row.data();
      float* o = out[r];
      for (int a = 0; a < cols;) {
        auto bound = [&](int c) { return static_cast<unsigned>(f[c]) <= 1u; };  // not kNone
        if (bound(a)) {
          o[a] = static_cast<float>(f[a]);
          ++a;
          continue;
        }
        int e = a;  // the run [a, e)
        while (e < cols && !bound(e)) ++e;
        Parabola* z = env.data();
        int k = -1;
        for (int q = std::max(0, a - 1); q <= std::min(cols - 1, e); ++q) {
          if (f[q] == kNone) continue;
          const int64_t h = f[q] + static_cast<int64_t>(q) * q;
          int64_t num = 0, den = 1;
          while (k >= 0) {  // where parabola q gets below parabola k
            num = h - z[k].h, den = 2 * static_cast<int64_t>(q - z[k].p);
            if (k == 0 || num * z[k].den > z[k].num * den) break;
            --k;
          }
          z[++k] = {q, h, num, den};
        }
        for (int q = a, j = 0; q < e; ++q) {
          while (j < k && z[j + 1].num < q * z[j + 1].den) ++j;
          const int p = z[j].p;
          o[q] = std::sqrt(static_cast<float>((q - p) * (q - p) + f[p]));
        }
        a = e;
      }
    }
  });
  return out;
}

}  // namespace stevedore
