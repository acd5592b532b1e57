#include "vision/segmenters/metrics.hpp"

#include <algorithm>
#include <string>
#include <unordered_map>

namespace stevedore {

Status SegmentationMetricsParams::Validate() const {
  if (!(overlap_threshold > 0.5 && overlap_threshold <= 1.0))
    return OutOfRange("metrics.overlap_threshold = " + std::to_string(overlap_threshold) +
                      ", must be in (0.5, 1]");
  if (min_truth_points < 0)
    return OutOfRange("metrics.min_truth_points = " + std::to_string(min_truth_points) +
                      ", must be >= 0");
  return {};
}

namespace {

/// Dense ids for the labels > 0 of `labels` restricted to `mask`.
std::vector<int> Compact(const std::vector<uint32_t>& labels,
                         const std::vector<uint32_t>& truth,
                         int& count) {
  std::unordered_map<uint32_t, int> ids;
  std::vector<int> out(labels.size(), -1);
  // Ids in order of the label values, so results do not depend on hashing.
  std::vector<uint32_t> values;
  for (size_t i = 0; i < labels.size(); ++i)
    if (truth[i] > 0 && labels[i] > 0) values.push_back(labels[i]);
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  for (size_t k = 0; k < values.size(); ++k) ids[values[k]] = static_cast<int>(k);
  for (size_t i = 0; i < labels.size(); ++i)
    if (truth[i] > 0 && labels[i] > 0) out[i] = ids[labels[i]];
  count = static_cast<int>(values.size());
  return out;
}

struct Overlap {
  int g, p;
  size_t n;
};

}  // namespace

SegmentationMetrics EvaluateSegmentation(const std::vector<uint32_t>& predicted,
                                         const std::vector<uint32_t>& truth_in,
                                         const SegmentationMetricsParams& params) {
  SegmentationMetrics m;
  if (Status s = params.Validate(); !s.ok()) {
    m.status = s;
    return m;
  }
  if (predicted.size() != truth_in.size()) {
    m.status =
        InvalidArgument("metrics: " + std::to_string(predicted.size()) + " predicted labels for " +
                        std::to_string(truth_in.size()) + " truth labels");
    return m;
  }
  std::vector<uint32_t> truth = truth_in;
  if (params.min_truth_points > 0) {
    std::unordered_map<uint32_t, size_t> size;
    for (uint32_t l : truth) ++size[l];
    for (uint32_t& l : truth)
      if (size[l] < static_cast<size_t>(params.min_truth_points)) l = 0;
  }
  int G = 0, P = 0;
  const std::vector<int> g_of = Compact(truth, truth, G);
  const std::vector<int> p_of = Compact(predicted, truth, P);
  if (G == 0) {
    m.status = FailedPrecondition("metrics: no point has a ground-truth label > 0");
    return m;
  }
  m.truth_segments = G;
  m.predicted_segments = P;
  std::vector<size_t> g_size(static_cast<size_t>(G), 0), p_size(static_cast<size_t>(P), 0);
  std::vector<uint64_t> keys;
  keys.reserve(truth.size());
  for (size_t i = 0; i < truth.size(); ++i) {
    if (g_of[i] < 0) continue;
    ++m.evaluated_points;
    ++g_size[static_cast<size_t>(g_of[i])];
    if (p_of[i] < 0) {
      ++m.unlabelled_points;
      continue;
    }
    ++p_size[static_cast<size_t>(p_of[i])];
    keys.push_back((static_cast<uint64_t>(g_of[i]) << 32) | static_cast<uint32_t>(p_of[i]));
  }
  std::sort(keys.begin(), keys.end());
  std::vector<Overlap> overlaps;
  for (size_t k = 0; k < keys.size();) {
    size_t e = k;
    while (e < keys.size() && keys[e] == keys[k]) ++e;
    overlaps.push_back(
        {static_cast<int>(keys[k] >> 32), static_cast<int>(keys[k] & 0xFFFFFFFF), e - k});
    k = e;
  }
  const double T = params.overlap_threshold;

  // 001 sec. 3.1: one-to-one pairing, greedy by overlap (ties: smaller ids).
  {
    std::vector<Overlap> sorted = overlaps;
    std::stable_sort(sorted.begin(), sorted.end(),
                     [](const Overlap& a, const Overlap& b) { return a.n > b.n; });
    std::vector<uint8_t> g_used(static_cast<size_t>(G), 0), p_used(static_cast<size_t>(P), 0);
    size_t correct = 0;
    for (const Overlap& o : sorted) {
      if (g_used[static_cast<size_t>(o.g)] || p_used[static_cast<size_t>(o.p)]) continue;
      g_used[static_cast<size_t>(o.g)] = p_used[static_cast<size_t>(o.p)] = 1;
      correct += o.n;
      ++m.paired;
    }
    m.pointwise_accuracy = static_cast<double>(correct) / static_cast<double>(m.evaluated_points);
  }

  // Hoover et al.: correct, then over, then under; the rest missed / noise.
  std::vector<uint8_t> g_done(static_cast<size_t>(G), 0), p_done(static_cast<size_t>(P), 0);
  auto frac_g = [&](const Overlap& o) {
    return static_cast<double>(o.n) / static_cast<double>(g_size[static_cast<size_t>(o.g)]);
  };
  auto frac_p = [&](const Overlap& o) {
    return static_cast<double>(o.n) / static_cast<double>(p_size[static_cast<size_t>(o.p)]);
  };
  for (const Overlap& o : overlaps) {
    if (frac_g(o) >= T && frac_p(o) >= T && !g_done[static_cast<size_t>(o.g)] &&
        !p_done[static_cast<size_t>(o.p)]) {
      g_done[static_cast<size_t>(o.g)] = p_done[static_cast<size_t>(o.p)] = 1;
      ++m.hoover.correct;
    }
  }
  // overlaps are sorted by (g, p): each true region's overlaps are contiguous.
  for (size_t k = 0; k < overlaps.size();) {
    size_t e = k;
    while (e < overlaps.size() && overlaps[e].g == overlaps[k].g) ++e;
    const int g = overlaps[k].g;
    if (!g_done[static_cast<size_t>(g)]) {
      std::vector<int> pieces;
      size_t sum = 0;
      for (size_t j = k; j < e; ++j)
        if (!p_done[static_cast<size_t>(overlaps[j].p)] && frac_p(overlaps[j]) >= T) {
          pieces.push_back(overlaps[j].p);
          sum += overlaps[j].n;
        }
      if (pieces.size() >= 2 &&
          static_cast<double>(sum) >= T * static_cast<double>(g_size[static_cast<size_t>(g)])) {
        g_done[static_cast<size_t>(g)] = 1;
        for (int p : pieces) p_done[static_cast<size_t>(p)] = 1;
        ++m.hoover.over;
        m.hoover.over_pieces += static_cast<int>(pieces.size());
      }
    }
    k = e;
  }
  {
    std::vector<Overlap> by_p = overlaps;
    std::stable_sort(by_p.begin(), by_p.end(),
                     [](const Overlap& a, const Overlap& b) { return a.p < b.p; });
    for (size_t k = 0; k < by_p.size();) {
      size_t e = k;
      while (e < by_p.size() && by_p[e].p == by_p[k].p) ++e;
      const int p = by_p[k].p;
      if (!p_done[static_cast<size_t>(p)]) {
        std::vector<int> parts;
        size_t sum = 0;
        for (size_t j = k; j < e; ++j)
          if (!g_done[static_cast<size_t>(by_p[j].g)] && frac_g(by_p[j]) >= T) {
            parts.push_back(by_p[j].g);
            sum += by_p[j].n;
          }
        if (parts.size() >= 2 &&
            static_cast<double>(sum) >= T * static_cast<double>(p_size[static_cast<size_t>(p)])) {
          p_done[static_cast<size_t>(p)] = 1;
          for (int g : parts) g_done[static_cast<size_t>(g)] = 1;
          ++m.hoover.under;
          m.hoover.under_truth += static_cast<int>(parts.size());
        }
      }
      k = e;
    }
  }
  for (int g = 0; g < G; ++g) m.hoover.missed += g_done[static_cast<size_t>(g)] ? 0 : 1;
  for (int p = 0; p < P; ++p) m.hoover.noise += p_done[static_cast<size_t>(p)] ? 0 : 1;
  m.noisy_ratio =
      static_cast<double>(m.unlabelled_points) / static_cast<double>(m.evaluated_points);

  // 003 Table II from the same relations.
  m.table2.surfaces = G;
  m.table2.over = m.hoover.over;
  m.table2.under = m.hoover.under_truth - m.hoover.under;
  m.table2.missed = m.hoover.missed;
  m.table2.correct = m.hoover.correct + m.hoover.under;
  m.table2.r = static_cast<double>(m.table2.correct) / static_cast<double>(G);
  m.status = Status::Ok();
  return m;
}

}  // namespace stevedore
