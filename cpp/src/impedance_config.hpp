// YAML of the surface-following task: the obstacle surfaces, the contact state
// machine and the Cartesian impedance gains. Every error is a ConfigError
// naming its dotted key (e.g. "controller.impedance.stiffness[1]").
//
//   surfaces:                        # top level: shared with the plant
//     - name: obstacle               # optional when there is one surface
//       type: circle                 # line | circle | polyline
//       center: [0.35, 0.25]         # circle [m]
//       radius: 0.1                  # circle [m]
//     # line:     a: [x, y], b: [x, y]      (outward = left of a -> b)
//     # polyline: points: [[x, y], ...]     (outward = left of each segment)
//   controller:
//     impedance:
//       stiffness: [10.0, 10.0]      # K_c diagonal [N/m] (or one number)
//       damping: [1.0, 1.0]          # D_c diagonal [N s/m] (or one number)
//       integral_gain: 20.0          # I_c [N/(m s)]
//       integral_limit: 0.05         # |integral| clamp [m s]
//       null_space:                  # optional; off when absent
//         enabled: false
//         posture: 0.0               # [rad], one number or n
//         stiffness: 0.0             # K_p [N m/rad]
//         damping: 0.0               # D_p [N m s/rad]
//     contact:
//       surface: obstacle            # a name in `surfaces`; optional with one surface
//       source: force_sensor         # force_sensor | geometry
//       x0: [0.4, 0.163]             # first contact point [m]
//       x_target: [0.3, 0.163]       # target on the surface [m]
//       delta: 0.005                 # the keys below are optional (defaults of ContactConfig)
//       approach_delta: 0.012
//       epsilon: 0.005
//       settle_time: 0.5
//       settle_speed: 0.002
//       contact_lost_time: 0.2
//       force_on: 0.05
//       force_off: 0.02
//       distance_on: 0.0
//       distance_off: 0.002
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "softarm/contact_state_machine.hpp"
#include "softarm/impedance_controller.hpp"
#include "softarm/surface.hpp"
#include "yaml_reader.hpp"

namespace softarm {

// One entry of `surfaces` (a map with `type` and its primitive's keys).
Surface parseSurface(const detail::YamlSection& entry);

// The list `parent.<name>` (at least one entry; names unique) as (name, surface)
// pairs in file order; the name is "" for an entry without one. (A pair, not a
// struct: controller_config.hpp has its own NamedSurface.)
std::vector<std::pair<std::string, Surface>> parseSurfaces(const detail::YamlSection& parent,
                                        const char* name = "surfaces");

// The `impedance` map for an arm of n segments.
ImpedanceGains parseImpedanceGains(const detail::YamlSection& impedance, int n);

// The `contact` map without its `surface` key (resolved by parseImpedanceTask).
ContactConfig parseContactConfig(const detail::YamlSection& contact);

struct ImpedanceTaskConfig {
  ImpedanceGains gains;
  ContactConfig contact;
  std::string surface_name;  // the surface the state machine follows
  Surface surface;
};

// controller.impedance, controller.contact and the top-level surfaces of a
// parsed document (other keys of `controller` are left to their own loaders).
ImpedanceTaskConfig parseImpedanceTask(const YAML::Node& document, const std::string& source,
                                       int n);
ImpedanceTaskConfig loadImpedanceTask(const std::string& path, int n);

}  // namespace softarm
