#pragma once
// The k-th smallest of n values (what std::nth_element leaves at position k) without reordering
// all n of them: the medians and quantiles of the pose stages (a face's |plane distances|, the
// depth samples) run over 10-20 k values, where introselect's partitions cost more than the
// distance computation before them (perf of BM_DetectBoxes).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace stevedore {

/// The k-th smallest (0-based) of value(0), ..., value(n - 1); k < n. The same value as
/// std::nth_element over the n values (the k-th order statistic is unique as a value), found
/// by bracketing it between two quantiles of an evenly strided sample, one pass that counts
/// the values below the bracket and keeps those inside, and std::nth_element on those; when the
/// bracket misses (an unlucky sample) or a value is NaN, std::nth_element on all n. `scratch`
/// is reused between calls.
template <typename ValueAt>
double KthSmallest(size_t n, size_t k, ValueAt&& value, std::vector<double>& scratch) {
  auto select_all = [&] {
    scratch.resize(n);
    for (size_t i = 0; i < n; ++i) scratch[i] = value(i);
    std::nth_element(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(k),
                     scratch.end());
    return scratch[k];
  };
  // Below a few thousand values the bracketing pass saves less than it costs.
  constexpr size_t kMinN = 2048, kSample = 256, kHalfWindow = 24;
  if (n < kMinN) return select_all();
  double sample[kSample];
  for (size_t s = 0; s < kSample; ++s) sample[s] = value(s * n / kSample);
  for (double v : sample)
    if (std::isnan(v)) return select_all();
  std::sort(sample, sample + kSample);
  const size_t at = k * kSample / n;
  const double lo = sample[at > kHalfWindow ? at - kHalfWindow : 0];
  const double hi = sample[std::min(kSample - 1, at + kHalfWindow)];
  scratch.clear();
  size_t below = 0, above = 0;
  for (size_t i = 0; i < n; ++i) {
    const double v = value(i);
    if (v < lo)
      ++below;
    else if (v > hi)
      ++above;
    else if (v == v)  // NaN falls in no class and is caught by the count below
      scratch.push_back(v);
  }
  if (below + above + scratch.size() != n || k < below || k >= below + scratch.size())
    return select_all();
  const auto kth = scratch.begin() + static_cast<std::ptrdiff_t>(k - below);
  std::nth_element(scratch.begin(), kth, scratch.end());
  return *kth;
}

}  // namespace stevedore
