#pragma once
// What the benchmarks that print ratios share: Google Benchmark's console output, plus each
// benchmark's real times kept for a summary of ours against the reference measured in the same
// run.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

namespace stevedore::bench {

class MedianReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& run : runs)
      if (!run.error_occurred &&
          (run.run_type == Run::RT_Iteration || run.aggregate_name == "median"))
        times_ms_[run.run_name.function_name + (run.run_type == Run::RT_Iteration ? "" : "@median")]
            .push_back(run.GetAdjustedRealTime());
    ConsoleReporter::ReportRuns(runs);
  }

  /// The median real time of benchmark `name` over its repetitions, or its median aggregate
  /// when only aggregates were reported; 0 if it did not run (or failed).
  double Median(const std::string& name) const {
    auto it = times_ms_.find(name);
    if (it == times_ms_.end()) it = times_ms_.find(name + "@median");
    if (it == times_ms_.end() || it->second.empty()) return 0;
    std::vector<double> v = it->second;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  }

 private:
  std::map<std::string, std::vector<double>> times_ms_;
};

}  // namespace stevedore::bench
