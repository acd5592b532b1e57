#include "vision/detect/flooding.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include "core/parallel.hpp"
#include "vision/detect/regions.hpp"

namespace stevedore {

namespace {

constexpr double kLevelsPerUnit = 8.0;  ///< flooding priorities quantised to 1/8 px levels

/// A run of mask pixels in one row: columns [c0, c1).
struct Run {
  int row = 0, c0 = 0, c1 = 0;
};

/// Meyer's flooding of one connected component of the mask (4-connected; its runs in raster
/// order, tight bounding box `box`), on copies of its window (the box plus 2 px: the sources
/// beside it and their neighbours) without bounds checks. Hierarchical queue: highest priority
/// first, FIFO within a level, as FIFO lists threaded through the window. Writes only the
/// component's pixels.
void FloodComponent(const std::vector<Run>& runs,
                    const cv::Rect& box,
                    const cv::Mat1b& mask,
                    const cv::Mat1f& priority,
                    int levels,
                    cv::Mat1i& labels) {
  const int rows = labels.rows, cols = labels.cols;
  constexpr int kPad = 2;
  const int x0 = box.x - kPad, y0 = box.y - kPad;
  const int w = box.width + 2 * kPad, h = box.height + 2 * kPad;
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<int> lab(n, 0), next(n, -1);
  std::vector<float> pri(n, 0.0f);
  std::vector<uint8_t> state(n, 0);  // 1: pixel of the component, 2: and queued
  for (const Run& run : runs)
    std::fill_n(state.begin() + static_cast<std::ptrdiff_t>((run.row - y0) * w + run.c0 - x0),
                run.c1 - run.c0, uint8_t{1});
  for (int y = 0; y < h; ++y) {
    const int r = y0 + y;
    if (r < 0 || r >= rows) continue;
    const int ca = std::max(0, x0), cb = std::min(cols, x0 + w);
    const int* lr = labels[r];
    const uint8_t* mr = mask[r];
    const float* pr = priority[r];
    const size_t row = static_cast<size_t>(y) * w;
    for (int c = ca; c < cb; ++c) {
      const size_t i = row + static_cast<size_t>(c - x0);
      // Other components' pixels read as 0: their tasks write them (and no pixel of this one
      // touches them); pixels outside the mask keep their marker, which may be a source.
      lab[i] = state[i] || !mr[c] ? lr[c] : 0;
      pri[i] = pr[c];
    }
  }
  auto level_of = [&](size_t i) {
    const double p = std::max(0.0, static_cast<double>(pri[i]));
    return levels - 1 - std::min(levels - 1, static_cast<int>(p * kLevelsPerUnit));
  };
  std::vector<int> head(static_cast<size_t>(levels), -1), tail(static_cast<size_t>(levels), -1);
  auto push = [&](int level, int i) {
    int& t = tail[static_cast<size_t>(level)];
    (t < 0 ? head[static_cast<size_t>(level)] : next[static_cast<size_t>(t)]) = i;
    t = i;
  };
  const int off[4] = {-w, w, -1, 1};  // up, down, left, right
  auto push_neighbours = [&](int i, int min_level) {
    for (int o : off) {
      const size_t j = static_cast<size_t>(i + o);
      if (state[j] != 1 || lab[j] != 0) continue;
      state[j] = 2;
      // A neighbour never floods before the pixel that reached it.
      push(std::max(min_level, level_of(j)), static_cast<int>(j));
    }
  };
  // The sources in raster order (a subsequence of the whole image's raster order): labelled
  // pixels of the box and of the ring around it.
  for (int y = 1; y < h - 1; ++y)
    for (int x = 1; x < w - 1; ++x) {
      const int i = y * w + x;
      if (lab[static_cast<size_t>(i)] > 0) push_neighbours(i, 0);
    }
  for (int level = 0; level < levels; ++level)
    for (int i = head[static_cast<size_t>(level)]; i >= 0; i = next[static_cast<size_t>(i)]) {
      int best = 0;
      float best_p = -1e30f;
      for (int o : off) {
        const size_t j = static_cast<size_t>(i + o);
        if (lab[j] > 0 && pri[j] > best_p) best = lab[j], best_p = pri[j];
      }
      if (best == 0) continue;
      lab[static_cast<size_t>(i)] = best;
      push_neighbours(i, level);
    }
  for (const Run& run : runs)
    std::copy_n(lab.begin() + static_cast<std::ptrdiff_t>((run.row - y0) * w + run.c0 - x0),
                run.c1 - run.c0, labels[run.row] + run.c0);
}

}  // namespace

cv::Mat1i FloodFromMarkers(const cv::Mat1i& markers,
                           const cv::Mat1b& mask,
                           const cv::Mat1f& priority) {
  // Hierarchical queue (Meyer's flooding): priorities quantised to 1/8 px levels, highest
  // first, FIFO within a level. O(pixels), deterministic. A region floods only within the
  // 4-connected component of the mask it starts in, and the order of one component's pixels
  // in the queue does not depend on the others': each component is flooded on its own, all
  // cores (one task a component; the same labels as one queue over the whole image).
  cv::Mat1i labels = markers.clone();
  const int rows = labels.rows, cols = labels.cols;
  double max_p = 0;
  cv::minMaxLoc(priority, nullptr, &max_p);
  const int levels = static_cast<int>(std::ceil(std::max(0.0, max_p) * kLevelsPerUnit)) + 2;
  // The components from the mask's runs (row bands, all cores), joined where runs of
  // neighbouring rows overlap (union-find over the runs).
  const int nbands = std::clamp(rows / 32, 1, 8);
  std::vector<std::vector<Run>> band_runs(static_cast<size_t>(nbands));
  ParallelTasks(band_runs.size(), 0, [&](size_t b) {
    const int r0 = static_cast<int>(rows * b / band_runs.size());
    const int r1 = static_cast<int>(rows * (b + 1) / band_runs.size());
    for (int r = r0; r < r1; ++r) {
      const uint8_t* mr = mask[r];
      for (int c = 0; c < cols;) {
        if (!mr[c]) {
          ++c;
          continue;
        }
        const int c0 = c;
        while (c < cols && mr[c]) ++c;
        band_runs[b].push_back({r, c0, c});
      }
    }
  });
  std::vector<Run> runs;
  for (const auto& br : band_runs) runs.insert(runs.end(), br.begin(), br.end());
  std::vector<int> parent(runs.size());
  std::iota(parent.begin(), parent.end(), 0);
  for (size_t above = 0, k = 0; k < runs.size(); ++k) {
    // Runs of the row above that may overlap run k: from the first one ending after its start.
    while (above < k && (runs[above].row < runs[k].row - 1 ||
                         (runs[above].row == runs[k].row - 1 && runs[above].c1 <= runs[k].c0)))
      ++above;
    for (size_t j = above; j < k && runs[j].row == runs[k].row - 1 && runs[j].c0 < runs[k].c1;
         ++j) {
      const int a = FindRoot(parent, static_cast<int>(j)),
                b = FindRoot(parent, static_cast<int>(k));
      if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
    }
  }
  std::vector<int> comp_of(runs.size(), -1);
  std::vector<std::vector<Run>> comp_runs;
  std::vector<cv::Rect> boxes;
  std::vector<size_t> area;
  for (size_t k = 0; k < runs.size(); ++k) {
    int& id = comp_of[static_cast<size_t>(FindRoot(parent, static_cast<int>(k)))];
    if (id < 0) {
      id = static_cast<int>(comp_runs.size());
      comp_runs.emplace_back();
      boxes.push_back({runs[k].c0, runs[k].row, runs[k].c1 - runs[k].c0, 1});
      area.push_back(0);
    }
    const size_t c = static_cast<size_t>(id);
    comp_runs[c].push_back(runs[k]);
    boxes[c] |= cv::Rect(runs[k].c0, runs[k].row, runs[k].c1 - runs[k].c0, 1);
    area[c] += static_cast<size_t>(runs[k].c1 - runs[k].c0);
  }
  std::vector<size_t> order(comp_runs.size());  // largest first: the last task is a small one
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return area[a] > area[b]; });
  ParallelTasks(order.size(), 0, [&](size_t t) {
    const size_t c = order[t];
    FloodComponent(comp_runs[c], boxes[c], mask, priority, levels, labels);
  });
  return labels;
}

cv::Mat1i GrowRegions(const cv::Mat1i& labels, const cv::Mat1b& mask_in, int max_steps) {
  const int rows = labels.rows, cols = labels.cols;
  cv::Mat1i out(labels.size());
  const cv::Mat1b mask = mask_in.isContinuous() ? mask_in : mask_in.clone();
  // The first frontier: labelled pixels with a free mask pixel beside them (not the interior,
  // which is most of the image), in raster order: row bands on all cores, each copying its
  // rows and listing its frontier, joined in band order.
  const int nbands = std::clamp(rows / 32, 1, 8);
  std::vector<std::vector<cv::Point>> band_frontier(static_cast<size_t>(nbands));
  ParallelTasks(band_frontier.size(), 0, [&](size_t b) {
    const int r0 = static_cast<int>(rows * b / band_frontier.size());
    const int r1 = static_cast<int>(rows * (b + 1) / band_frontier.size());
    auto free = [&](int r, int c) { return labels(r, c) == 0 && mask(r, c); };
    for (int r = r0; r < r1; ++r) {
      const int* lr = labels[r];
      std::copy(lr, lr + cols, out[r]);
      for (int c = 0; c < cols; ++c) {
        if (lr[c] <= 0) continue;
        if ((r > 0 && free(r - 1, c)) || (r + 1 < rows && free(r + 1, c)) ||
            (c > 0 && free(r, c - 1)) || (c + 1 < cols && free(r, c + 1)))
          band_frontier[b].push_back({c, r});
      }
    }
  });
  std::vector<cv::Point> frontier, next;
  for (const auto& f : band_frontier) frontier.insert(frontier.end(), f.begin(), f.end());
  // Breadth-first steps, a pixel to the first frontier pixel that reaches it (up, down, left,
  // right), on the flat arrays.
  int* o = out[0];
  const uint8_t* m = mask[0];
  for (int step = 0; step < max_steps && !frontier.empty(); ++step) {
    next.clear();
    for (const cv::Point& p : frontier) {
      const size_t i = static_cast<size_t>(p.y) * cols + p.x;
      const int l = o[i];
      auto grow = [&](size_t j, int x, int y) {
        if (o[j] != 0 || !m[j]) return;
        o[j] = l;
        next.push_back({x, y});
      };
      if (p.y > 0) grow(i - cols, p.x, p.y - 1);
      if (p.y + 1 < rows) grow(i + cols, p.x, p.y + 1);
      if (p.x > 0) grow(i - 1, p.x - 1, p.y);
      if (p.x + 1 < cols) grow(i + 1, p.x + 1, p.y);
    }
    frontier.swap(next);
  }
  return out;
}

}  // namespace stevedore
