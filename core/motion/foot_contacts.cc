#include "core/motion/foot_contacts.h"

#include <algorithm>

namespace motionprior::motion {

std::vector<double> HorizontalSpeed(const std::vector<Eigen::Vector3d>& track, double fps) {
  const size_t n = track.size();
  std::vector<double> speed(n, 0.0);
  if (n < 2) return speed;
  for (size_t f = 0; f < n; ++f) {
    const size_t a = f == 0 ? 0 : f - 1, b = f + 1 == n ? n - 1 : f + 1;
    Eigen::Vector3d d = track[b] - track[a];
    d.y() = 0.0;
    speed[f] = d.norm() * fps / static_cast<double>(b - a);
  }
  return speed;
}

std::vector<bool> FootContacts(const std::vector<Eigen::Vector3d>& track, double fps,
                               const FootContactOptions& options) {
  std::vector<bool> contact(track.size(), false);
  if (track.empty()) return contact;
  double lowest = track[0].y();
  for (const Eigen::Vector3d& p : track) lowest = std::min(lowest, p.y());
  const std::vector<double> speed = HorizontalSpeed(track, fps);
  for (size_t f = 0; f < track.size(); ++f) {
    contact[f] = track[f].y() - lowest < options.height && speed[f] < options.speed;
  }
  return contact;
}

}  // namespace motionprior::motion
