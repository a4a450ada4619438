// The `estimator` section of the controller config (SPEC 3, 6):
//
//   controller:
//     estimator:
//       body_ids: [-1, 1, 2, 3, 4, 5]   # frames 0..n; -1 for frame 0: base not tracked
//       base_pose: [0.0, 0.0, 0.0]       # optional: x [m], y [m], θ [rad] of an untracked base
//       plane: xy                        # optional: xy (default), yz or zx
//       quaternion_tolerance: 1.0e-3     # optional: | |quat| − 1 | allowed
//       measurement_noise: 2.0e-3        # optional: σ of a measured q_i [rad]
//       process_noise: 50.0              # optional: white-jerk density [rad/s³/√Hz]
//
// Unknown keys, wrong sizes, repeated ids and out-of-range values are
// ConfigErrors naming the key (e.g. controller.estimator.body_ids[3]).
#pragma once

#include "softarm/mocap_estimator.hpp"
#include "yaml_reader.hpp"

namespace softarm {

// `section` is the estimator map itself (its key() prefixes every error);
// n is the number of segments of the arm.
EstimatorConfig parseEstimatorConfig(const detail::YamlSection& section, int n);

}  // namespace softarm
