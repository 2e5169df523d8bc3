// File: foot_contacts.h
//
// When a foot of a captured motion is on the ground, from its track alone:
// within `height` of its lowest point in the clip while moving slower than
// `speed` horizontally (Y up, metres). Retargeting places the body's floor
// by these frames (retarget.h) and the quality report judges the result's
// feet during them (retarget_quality.h).
#ifndef MOTIONPRIOR_CORE_MOTION_FOOT_CONTACTS_H_
#define MOTIONPRIOR_CORE_MOTION_FOOT_CONTACTS_H_

#include <Eigen/Core>
#include <vector>

namespace motionprior::motion {

struct FootContactOptions {
  double height = 0.05;  // metres above the track's lowest point
  double speed = 0.25;   // metres per second, horizontal
};

// Horizontal (X, Z) speed per frame by central differences (one-sided at
// the ends), metres per second.
std::vector<double> HorizontalSpeed(const std::vector<Eigen::Vector3d>& track, double fps);

// Per frame: is the foot on the ground.
std::vector<bool> FootContacts(const std::vector<Eigen::Vector3d>& track, double fps,
                               const FootContactOptions& options = {});

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_FOOT_CONTACTS_H_
