// A detection as the PLC's result: the result code and the reason when boxes were found but
// none is a pick.
#include "plc/detection_result.hpp"

#include <gtest/gtest.h>

namespace stevedore::plc {
namespace {

Detection FoundButNonePickable() {
  Detection det;
  det.status = {};
  for (const char* why : {"the suction area 0.200 x 0.150 m with 0.020 m margins does not fit",
                          "the suction area 0.200 x 0.150 m with 0.020 m margins does not fit",
                          "confidence 0.20 < picks.min_confidence 0.50"}) {
    DetectedBox b;
    b.id = static_cast<int>(det.boxes.size());
    b.not_pickable_reason = why;
    det.boxes.push_back(b);
  }
  return det;
}

TEST(PlcResultOf, BoxesFoundButNonePickableSaySoWithTheReason) {
  const PlcResult r = PlcResultOf(FoundButNonePickable(), Frame::kSensor);
  EXPECT_EQ(r.code, ResultCode::kNonePickable);
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(r.unpickable_count, 3);
  EXPECT_EQ(r.unpickable_reason, UnpickableReason::kGripperFit);  // two of the three
}

TEST(PlcResultOf, NoBoxesIsNoObjects) {
  Detection det;
  det.status = {};
  const PlcResult r = PlcResultOf(det, Frame::kSensor);
  EXPECT_EQ(r.code, ResultCode::kNoObjects);
  EXPECT_EQ(r.unpickable_count, 0);
  EXPECT_EQ(r.unpickable_reason, UnpickableReason::kNone);
}

TEST(PlcResultOf, EveryReasonOfThePickPlannerHasItsCode) {
  EXPECT_EQ(UnpickableReasonOf(""), UnpickableReason::kNone);
  EXPECT_EQ(UnpickableReasonOf("confidence 0.2 < picks.min_confidence 0.5"),
            UnpickableReason::kConfidence);
  EXPECT_EQ(UnpickableReasonOf("outside the workspace (base frame centre 1, 2, 3 m)"),
            UnpickableReason::kWorkspace);
  EXPECT_EQ(UnpickableReasonOf("blocked by box 4 resting on it"), UnpickableReason::kBlocked);
  EXPECT_EQ(UnpickableReasonOf("something new"), UnpickableReason::kOther);
}

}  // namespace
}  // namespace stevedore::plc
