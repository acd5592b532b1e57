#include "record/recording_source.hpp"

namespace stevedore::record {

Expected<RecordingSource> RecordingSource::Open(const std::string& dir, bool loop) {
  auto files = ListRecordings(dir);
  if (!files) return files.status();
  if (files->empty()) return FailedPrecondition(dir + ": no recordings (*.stvrec)");
  RecordingSource s;
  s.dir_ = dir;
  s.loop_ = loop;
  s.files_ = std::move(*files);
  return s;
}

Expected<CycleRecord> RecordingSource::Next() {
  if (next_ >= files_.size()) {
    if (!loop_)
      return OutOfRange(dir_ + ": all " + std::to_string(files_.size()) + " recordings replayed");
    auto files = ListRecordings(dir_);
    if (!files) return files.status();
    if (files->empty()) return FailedPrecondition(dir_ + ": no recordings (*.stvrec)");
    files_ = std::move(*files);
    next_ = 0;
  }
  last_path_ = files_[next_++];
  return ReadRecording(last_path_);
}

}  // namespace stevedore::record
