// The detector on one wall where single cartons carry one real-carton feature each: a white
// label on black print (the range walk reads them 5.6 mm apart), a dent, an open flap's
// groove, and two touching cartons with the same label layout. Each carton is one box, and the
// two touching cartons are two. (The wall is uniform_medium seed 1, clean otherwise; the
// per-effect and per-preset figures are in docs/detection.md.) Stretch film is not here: on
// this wall a film over two neighbours (with the range walk on) leaves one or both without a
// box, depending on its standoff and on what stands next to it (docs/detection.md, "Left");
// FilmWrappedCartons in detect_realism_test.cpp measures the film preset instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "replay/detect_output.hpp"
#include "sim/ground_truth.hpp"
#include "sim/scene.hpp"
#include "sim/simulator.hpp"
#include "vision/box_eval.hpp"
#include "vision/detect/detect.hpp"

namespace stevedore {
namespace {

/// The front-layer carton at (column, row).
sim::SceneObject& At(sim::Scene& scene, int column, int row) {
  for (sim::SceneObject& o : scene.objects)
    if (o.kind == sim::SceneObject::Kind::kBox && o.layer == 0 && o.column == column &&
        o.row == row)
      return o;
  ADD_FAILURE() << "no front carton at column " << column << ", row " << row;
  return scene.objects.front();
}

/// A label in the middle of the front face (box frame: y across, z up).
sim::FacePatch Label() {
  sim::FacePatch p;
  p.y_min = -0.07, p.y_max = 0.05, p.z_min = -0.06, p.z_max = 0.03;
  p.reflectivity = 0.92;
  return p;
}

TEST(DetectEvidence, EachFeatureIsOneBoxAndTouchingTwinsAreTwo) {
  auto preset = sim::FindPreset("uniform_medium");
  ASSERT_TRUE(preset.ok());
  sim::Scene scene = sim::BuildScene(*preset, 1);
  std::map<std::string, int> feature;  // what -> carton id
  {
    // A white label on a block of black print: its outline reads 5.6 mm nearer than the print.
    sim::SceneObject& o = At(scene, 1, 2);
    sim::FacePatch print;
    print.y_min = -0.12, print.y_max = 0.10, print.z_min = -0.09, print.z_max = 0.07;
    print.reflectivity = 0.12;
    print.kind = sim::FacePatch::Kind::kPrint;
    o.patches = {print, Label()};
    feature["label on print"] = o.id;
  }
  {
    sim::SceneObject& o = At(scene, 2, 2);
    o.relief.active = true;
    o.relief.dents = {{0.04, -0.02, 0.06, 0.012}};  // 12 mm deep, 6 cm radius
    feature["dent"] = o.id;
  }
  {
    sim::SceneObject& o = At(scene, 3, 2);
    o.relief.active = true;
    o.relief.groove_z = 0.0, o.relief.groove_width = 0.004, o.relief.groove_depth = 0.006;
    o.relief.flap_lift = 0.003;
    feature["flap groove"] = o.id;
  }
  {
    // Twins: the right one moved against the left one (no gap, same depth and yaw), both with
    // the same label at the same place.
    sim::SceneObject& a = At(scene, 1, 3);
    sim::SceneObject& b = At(scene, 2, 3);
    const double side =
        b.T_container_object.translation().y() > a.T_container_object.translation().y() ? 1 : -1;
    b.T_container_object = a.T_container_object;
    b.T_container_object.translation().y() += side * a.size.y();
    a.patches = b.patches = {Label()};
    feature["twin (left)"] = a.id;
    feature["twin (right)"] = b.id;
  }
  sim::SimParams sp = sim::ParamsForPreset(*preset);
  sp.realism.range_walk.enabled = true;  // the labels read nearer
  auto sim = sim::Simulate(scene, sp, 1);
  ASSERT_TRUE(sim.ok()) << sim.status().message();
  const Detection det = DetectBoxes(sim->scan);
  ASSERT_TRUE(det.status.ok()) << det.status.message();
  const std::vector<ReferenceBox> refs = sim::ReferencesFromTruth(sim->truth);
  const std::vector<FaceRectangle> faces = replay::Faces(det);
  const BoxEvalResult eval = EvaluateBoxes(faces, refs, det.frame.T_sensor_pile);
  for (const auto& [what, id] : feature) {
    const auto ref =
        std::find_if(refs.begin(), refs.end(), [&](const ReferenceBox& r) { return r.id == id; });
    ASSERT_NE(ref, refs.end()) << what;
    const int index = static_cast<int>(ref - refs.begin());
    // Matched one-to-one at IoU >= 0.8, and no other detection covers half of it.
    double best = 0;
    for (const BoxMatch& m : eval.matches)
      if (m.reference == index) best = m.iou;
    EXPECT_GE(best, 0.8) << what << " (carton " << id << ")";
    int covering = 0;
    for (const FaceRectangle& f : faces)
      covering += FaceIoU(f, ref->face, det.frame.T_sensor_pile) >= 0.25;
    EXPECT_EQ(covering, 1) << what << " (carton " << id << "): " << covering << " boxes on it";
  }
  EXPECT_TRUE(det.range_walk.applied);
}

}  // namespace
}  // namespace stevedore
