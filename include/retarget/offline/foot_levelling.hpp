#pragma once
// Feet levelled where the person stands (OfflineOptions::levelFeet). A calibration frame fixes
// each foot's rotation H_R_R so that the robot's sole has the person's foot's orientation; but
// a skeleton's rest pose need not hold the feet as they stand on the ground. The CMU skeletons'
// rest pose turns the foot against its standing orientation by 10–25° (02_01 onto iCub: the
// sole 25° off level, as the median over the frames the person's left foot bears weight), so
// a robot that follows the feet stands on a corner. A person's foot that bears weight is flat
// on the ground: over those frames of the take, the sole's up axis is averaged in the sole's
// own frame, and the foot's H_R_R turned by the smallest rotation (about a horizontal axis of
// the sole: its heading is kept) that takes the sole's normal there. A turn beyond
// kMaxLevelling is not made: such a mean is no foot standing flat (a dance on the toes, floor
// work, a recording whose feet flip), and turning the calibration by it stood iCub's right
// sole 119° off the person's on CMU 05_06. Needs the whole take: an offline step, before the
// first frame.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "retarget/constraints/support_polygon.hpp"
#include "retarget/io/mapping_file.hpp"
#include "retarget/io/motion.hpp"
#include "retarget/kinematics/forward_kinematics.hpp"
#include "retarget/lie/so3.hpp"
#include "retarget/offline/feet_schedule.hpp"
#include "retarget/retargeting/link_map.hpp"

namespace retarget {

/// What levelling did to one foot of the mapping file.
struct FootLevelling {
  int link = -1;     // the mapped link turned (−1: none: no mapped link on the sole's body)
  long frames = 0;   // frames the person's foot bore weight
  double angle = 0;  // rad: the turn applied to the link's H_R_R
  // rad: the turn the frames of weight asked for (angle, or more than kMaxLevelling: not made)
  double offLevel = 0;
};

/// Frames of weight on a foot below which it is left as calibrated: too few to say how the
/// person's foot stands (a take with the feet in the air, or a second of shuffling).
inline constexpr double kLevellingSeconds = 0.25;
/// rad: the largest turn levelling makes (the CMU rest poses ask for 5–27°).
inline constexpr double kMaxLevelling = 45.0 * kPi / 180.0;

/// Levels each foot of `file` in `map` over the frames `person` says it bears weight (frame 0,
/// which the schedule counts as stance by default, excluded). A foot is turned only when a
/// mapped link follows the person's foot segment (`file.feet[i].human`) and lies on the sole's
/// rigid body. Returns one entry per foot.
inline std::vector<FootLevelling> levelFeet(LinkMap& map, const Model& model,
                                            const MappingFile& file, const Motion& motion,
                                            const std::vector<Sole>& soles,
                                            const PersonStance& person) {
  std::vector<FootLevelling> result(file.feet.size());
  Data data(model);
  forwardKinematics(model, data, Pose{}, Eigen::VectorXd::Zero(model.variableCount()));
  for (std::size_t i = 0; i < file.feet.size() && i < soles.size(); ++i) {
    FootLevelling& out = result[i];
    const Frame& soleFrame = model.frame(soles[i].frame);
    for (std::size_t l = 0; l < map.links.size(); ++l) {
      const MappedLink& link = map.links[l];
      const int frame = model.findFrame(link.robotLink);
      if (frame >= 0 && link.segment >= 0 &&
          map.segments[std::size_t(link.segment)] == file.feet[i].human &&
          model.frame(frame).body == soleFrame.body)
        out.link = int(l);
    }
    if (out.link < 0) continue;
    MappedLink& link = map.links[std::size_t(out.link)];
    // The sole's orientation in the link's frame: both on one body, constant.
    const Matrix3 link_R_sole =
        updateFramePlacement(model, data, model.findFrame(link.robotLink)).R.transpose() *
        soles[i].pose(model, data).R;
    Vector3 up = Vector3::Zero();  // the world's up axis in the sole's frame, summed
    double seconds = 0;
    for (std::size_t k = 1; k < motion.frames.size() && k < person.stance.size(); ++k) {
      if (!person.stance[k][i]) continue;
      const HumanFrame& f = motion.frames[k];
      if (link.segment >= f.segmentCount()) continue;
      const Matrix3 sole = map.robotWorld_R_humanWorld *
                           f.orientations[link.segment].toRotationMatrix() * link.H_R_R *
                           link_R_sole;
      up += sole.row(2).transpose();
      seconds += f.time - motion.frames[k - 1].time;
      ++out.frames;
    }
    if (seconds < kLevellingSeconds || !(up.norm() > 0)) continue;
    // Turning the sole by C (in its own frame) with C·e_z = ū puts the mean up axis on its
    // normal; in the link's frame that is link_R_sole · C · link_R_soleᵀ.
    const Matrix3 C =
        Eigen::Quaterniond::FromTwoVectors(Vector3::UnitZ(), up.normalized()).toRotationMatrix();
    out.offLevel = std::acos(std::clamp(up.normalized().z(), -1.0, 1.0));
    if (out.offLevel > kMaxLevelling) continue;
    out.angle = out.offLevel;
    link.H_R_R = link.H_R_R * link_R_sole * C * link_R_sole.transpose();
  }
  return result;
}

}  // namespace retarget
