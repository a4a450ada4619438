// Surface model, contact state machine and Cartesian impedance law
// (softarm.Surface, softarm.ContactStateMachine, softarm.ImpedanceController).
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <unordered_set>
#include <vector>

#include "model_args.hpp"
#include "numpy_args.hpp"
#include "softarm/contact_state_machine.hpp"
#include "softarm/impedance_controller.hpp"
#include "softarm/model.hpp"
#include "softarm/surface.hpp"

namespace py = pybind11;
using softarm::py_args::vector;

namespace softarm {
namespace {

Eigen::Vector2d vec2(const py::object& o, const char* name) { return vector(o, 2, name); }

// The state machine keeps `const char*` reasons (static storage in C++);
// reasons coming from Python are interned here so the pointers stay valid
// for the life of the process (node-based set: stable addresses).
const char* internReason(const std::string& reason) {
  static std::unordered_set<std::string> reasons;
  return reasons.insert(reason).first->c_str();
}

std::vector<Eigen::Vector2d> pointList(const py::object& obj) {
  auto a = py_args::asArray(obj, "points");
  if (a.ndim() != 2 || a.shape(1) != 2) {
    throw py::value_error("points: must be an (m, 2) array of [x, y] rows");
  }
  py_args::requireFinite(a.data(), a.size(), "points");
  std::vector<Eigen::Vector2d> points;
  for (py::ssize_t i = 0; i < a.shape(0); ++i) points.emplace_back(a.at(i, 0), a.at(i, 1));
  return points;
}

const char* kindName(Surface::Kind kind) {
  switch (kind) {
    case Surface::Kind::kLine:
      return "line";
    case Surface::Kind::kCircle:
      return "circle";
    case Surface::Kind::kPolyline:
      return "polyline";
  }
  return "unknown";
}

// softarm.ImpedanceController owns a copy of the controller's nominal model
// and its workspace, built from a softarm.Model (the model binding's own type
// is private to model_bindings.cpp, so it is read through its Python API).
struct PyImpedance {
  PyImpedance(const ModelParameters& p, const ImpedanceGains& g)
      : model(p), data(model), controller(model.n(), g) {}
  Model model;
  Data data;
  ImpedanceController controller;
};


ImpedanceGains makeGains(const py::object& stiffness, const py::object& damping,
                         double integral_gain, double integral_limit, bool null_space,
                         const py::object& posture, double null_stiffness, double null_damping) {
  auto diag2 = [](const py::object& o, const char* name) -> Eigen::Vector2d {
    if (py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o)) {
      return Eigen::Vector2d::Constant(o.cast<double>());
    }
    return vec2(o, name);
  };
  ImpedanceGains g;
  g.stiffness = diag2(stiffness, "stiffness");
  g.damping = diag2(damping, "damping");
  g.integral_gain = integral_gain;
  g.integral_limit = integral_limit;
  g.null_space = null_space;
  if (!posture.is_none()) g.posture = vector(posture, -1, "posture");
  g.null_stiffness = null_stiffness;
  g.null_damping = null_damping;
  // Sizes are checked against the arm by the controller; values here.
  validate(g, static_cast<int>(g.posture.size()));
  return g;
}

}  // namespace

void bindImpedance(py::module_& m) {
  // ---- surfaces ----
  py::class_<SurfacePoint>(m, "SurfacePoint", "Closest surface point with its frame.")
      .def_property_readonly("point", [](const SurfacePoint& s) { return s.point; })
      .def_property_readonly("normal", [](const SurfacePoint& s) { return s.normal; },
                             "Outward unit normal n_perp.")
      .def_property_readonly("tangent", [](const SurfacePoint& s) { return s.tangent; },
                             "n_par: the normal rotated by +90 degrees.")
      .def_readonly("signed_distance", &SurfacePoint::signed_distance,
                    "> 0 outside, < 0 penetrating [m].")
      .def("__repr__", [](const SurfacePoint& s) {
        return "<SurfacePoint point=(" + std::to_string(s.point.x()) + ", " +
               std::to_string(s.point.y()) + ") signed_distance=" +
               std::to_string(s.signed_distance) + ">";
      });

  py::class_<Surface>(m, "Surface", R"doc(
Obstacle surface of the contact state machine: line, circle (disc) or polyline.)doc")
      .def_static(
          "line",
          [](const py::object& a, const py::object& b) {
            return Surface::line(vec2(a, "a"), vec2(b, "b"));
          },
          py::arg("a"), py::arg("b"),
          "Infinite line through a and b; outward is the left of a -> b.")
      .def_static(
          "circle",
          [](const py::object& center, double radius) {
            return Surface::circle(vec2(center, "center"), radius);
          },
          py::arg("center"), py::arg("radius"), "Obstacle disc; outward is radial.")
      .def_static(
          "polyline", [](const py::object& points) { return Surface::polyline(pointList(points)); },
          py::arg("points"), "Open chain of (m, 2) points; outward is the left of each segment.")
      .def("closest",
           [](const Surface& s, const py::object& x) { return s.closest(vec2(x, "x")); },
           py::arg("x"), "Closest surface point to x (SurfacePoint).")
      .def_property_readonly("kind", [](const Surface& s) { return kindName(s.kind()); })
      .def_property_readonly("points",
                             [](const Surface& s) {
                               Eigen::MatrixX2d p(s.points().size(), 2);
                               for (size_t i = 0; i < s.points().size(); ++i) {
                                 p.row(static_cast<Eigen::Index>(i)) = s.points()[i].transpose();
                               }
                               return p;
                             })
      .def_property_readonly("radius", &Surface::radius)
      .def("__repr__",
           [](const Surface& s) {
             return std::string("<softarm.Surface ") + kindName(s.kind()) + ">";
           });

  // ---- contact state machine ----
  py::enum_<ContactState>(m, "ContactState")
      .value("IDLE", ContactState::kIdle)
      .value("APPROACHING", ContactState::kApproaching)
      .value("EXPLORING", ContactState::kExploring)
      .value("ARRIVED", ContactState::kArrived)
      .value("FAULT", ContactState::kFault);

  py::enum_<ContactSource>(m, "ContactSource")
      .value("FORCE_SENSOR", ContactSource::kForceSensor)
      .value("GEOMETRY", ContactSource::kGeometry);

  const ContactConfig defaults;
  py::class_<ContactConfig>(m, "ContactConfig", "Parameters of the contact state machine (SI).")
      .def(py::init([](const py::object& x0, const py::object& x_target, double delta,
                       double approach_delta, double epsilon, double settle_time,
                       double settle_speed, double contact_lost_time,
                       ContactSource source, double force_on, double force_off,
                       double distance_on, double distance_off) {
             ContactConfig c;
             c.x0 = vec2(x0, "x0");
             c.x_target = vec2(x_target, "x_target");
             c.delta = delta;
             c.approach_delta = approach_delta;
             c.epsilon = epsilon;
             c.settle_time = settle_time;
             c.settle_speed = settle_speed;
             c.contact_lost_time = contact_lost_time;
             c.source = source;
             c.force_on = force_on;
             c.force_off = force_off;
             c.distance_on = distance_on;
             c.distance_off = distance_off;
             validate(c);
             return c;
           }),
           py::arg("x0"), py::arg("x_target"), py::arg("delta") = defaults.delta,
           py::arg("approach_delta") = defaults.approach_delta,
           py::arg("epsilon") = defaults.epsilon, py::arg("settle_time") = defaults.settle_time,
           py::arg("settle_speed") = defaults.settle_speed,
           py::arg("contact_lost_time") = defaults.contact_lost_time,
           py::arg("source") = defaults.source, py::arg("force_on") = defaults.force_on,
           py::arg("force_off") = defaults.force_off,
           py::arg("distance_on") = defaults.distance_on,
           py::arg("distance_off") = defaults.distance_off)
      .def_property(
          "x0", [](const ContactConfig& c) { return c.x0; },
          [](ContactConfig& c, const py::object& v) { c.x0 = vec2(v, "x0"); })
      .def_property(
          "x_target", [](const ContactConfig& c) { return c.x_target; },
          [](ContactConfig& c, const py::object& v) { c.x_target = vec2(v, "x_target"); })
      .def_readwrite("delta", &ContactConfig::delta)
      .def_readwrite("approach_delta", &ContactConfig::approach_delta)
      .def_readwrite("epsilon", &ContactConfig::epsilon)
      .def_readwrite("settle_time", &ContactConfig::settle_time)
      .def_readwrite("settle_speed", &ContactConfig::settle_speed)
      .def_readwrite("contact_lost_time", &ContactConfig::contact_lost_time)
      .def_readwrite("source", &ContactConfig::source)
      .def_readwrite("force_on", &ContactConfig::force_on)
      .def_readwrite("force_off", &ContactConfig::force_off)
      .def_readwrite("distance_on", &ContactConfig::distance_on)
      .def_readwrite("distance_off", &ContactConfig::distance_off);

  py::class_<ContactOutput>(m, "ContactOutput", "References of one tick.")
      .def_property_readonly("x_d", [](const ContactOutput& o) { return o.x_d; })
      .def_property_readonly("n_par", [](const ContactOutput& o) { return o.n_par; })
      .def_property_readonly("n_perp", [](const ContactOutput& o) { return o.n_perp; })
      .def_readonly("exploring", &ContactOutput::exploring)
      .def_readonly("in_contact", &ContactOutput::in_contact);

  py::class_<ContactTransition>(m, "ContactTransition")
      .def_readonly("time", &ContactTransition::time)
      .def_readonly("from_state", &ContactTransition::from)
      .def_readonly("to_state", &ContactTransition::to)
      .def_property_readonly("reason",
                             [](const ContactTransition& t) { return std::string(t.reason); })
      .def("__repr__", [](const ContactTransition& t) {
        return "<ContactTransition t=" + std::to_string(t.time) + " " + toString(t.from) +
               " -> " + toString(t.to) + " (" + t.reason + ")>";
      });

  py::class_<ContactStateMachine>(m, "ContactStateMachine", R"doc(
Contact state machine of the notes' Algorithm 1: IDLE, APPROACHING, EXPLORING,
ARRIVED, FAULT. update() returns the references for the impedance law.)doc")
      .def(py::init<const ContactConfig&, const Surface&, size_t>(), py::arg("config"),
           py::arg("surface"), py::arg("transition_log_capacity") = 64)
      .def(
          "start",
          [](ContactStateMachine& s, double t, const py::object& x0, const py::object& x_target) {
            if (x0.is_none() != x_target.is_none()) {
              throw py::value_error("x0, x_target: give both or neither");
            }
            if (x0.is_none()) return s.start(t);
            return s.start(t, vec2(x0, "x0"), vec2(x_target, "x_target"));
          },
          py::arg("t"), py::arg("x0") = py::none(), py::arg("x_target") = py::none(),
          "Start (or restart) the task; False in FAULT.")
      .def("stop", &ContactStateMachine::stop, py::arg("t"))
      .def(
          "fault",
          [](ContactStateMachine& s, double t, const std::string& reason) {
            return s.fault(t, internReason(reason));
          },
          py::arg("t"), py::arg("reason"))
      .def("clear_fault", &ContactStateMachine::clearFault, py::arg("t"))
      .def(
          "update",
          [](ContactStateMachine& s, double t, const py::object& x, const py::object& force,
             bool sensor_valid) {
            return ContactOutput(s.update(t, vec2(x, "x"), vec2(force, "sensor_force"),
                                          sensor_valid));
          },
          py::arg("t"), py::arg("x"), py::arg("sensor_force"), py::arg("sensor_valid") = true,
          "One tick with the tip position x and the contact sensor's force.")
      .def_property_readonly("state", &ContactStateMachine::state)
      .def_property_readonly("output",
                             [](const ContactStateMachine& s) { return ContactOutput(s.output()); })
      .def_property_readonly("approach_point",
                             [](const ContactStateMachine& s) { return s.approachPoint(); })
      .def_property_readonly("last_contact_point",
                             [](const ContactStateMachine& s) { return s.lastContactPoint(); })
      .def_property_readonly("config", &ContactStateMachine::config)
      .def_property_readonly("surface", &ContactStateMachine::surface)
      .def_property_readonly("transition_count", &ContactStateMachine::transitionCount)
      .def_property_readonly("transitions",
                             [](const ContactStateMachine& s) {
                               std::vector<ContactTransition> out;
                               for (size_t i = 0; i < s.transitionsKept(); ++i) {
                                 out.push_back(s.transition(i));
                               }
                               return out;
                             },
                             "The kept transitions, oldest first.");

  // ---- impedance law ----
  const ImpedanceGains gains_defaults;
  py::class_<ImpedanceGains>(m, "ImpedanceGains", "Gains of the Cartesian impedance law.")
      .def(py::init(&makeGains), py::arg("stiffness"), py::arg("damping"),
           py::arg("integral_gain") = gains_defaults.integral_gain,
           py::arg("integral_limit") = gains_defaults.integral_limit,
           py::arg("null_space") = false, py::arg("posture") = py::none(),
           py::arg("null_stiffness") = 0.0, py::arg("null_damping") = 0.0)
      .def_property_readonly("stiffness", [](const ImpedanceGains& g) { return g.stiffness; })
      .def_property_readonly("damping", [](const ImpedanceGains& g) { return g.damping; })
      .def_readonly("integral_gain", &ImpedanceGains::integral_gain)
      .def_readonly("integral_limit", &ImpedanceGains::integral_limit)
      .def_readonly("null_space", &ImpedanceGains::null_space)
      .def_property_readonly("posture", [](const ImpedanceGains& g) { return g.posture; })
      .def_readonly("null_stiffness", &ImpedanceGains::null_stiffness)
      .def_readonly("null_damping", &ImpedanceGains::null_damping);

  py::class_<PyImpedance>(m, "ImpedanceController", R"doc(
Cartesian impedance law (notes Eq. 1) on a copy of the given softarm.Model:
tau = J^T (K_c (x_d - x) - D_c J dq) + C dq + G + K q + I_c J^T n_par s
[+ null-space posture term].)doc")
      .def(py::init([](const py::object& model, const ImpedanceGains& gains) {
             return new PyImpedance(py_args::modelParametersOf(model), gains);
           }),
           py::arg("model"), py::arg("gains"))
      .def(
          "compute",
          [](PyImpedance& s, const py::object& q, const py::object& dq, const py::object& x_d,
             const py::object& n_par, bool integrate, double dt) {
            const int n = s.model.n();
            return Eigen::VectorXd(s.controller.compute(
                s.model, s.data, vector(q, n, "q"), vector(dq, n, "dq"), vec2(x_d, "x_d"),
                vec2(n_par, "n_par"), integrate, dt));
          },
          py::arg("q"), py::arg("dq"), py::arg("x_d"), py::arg("n_par"), py::arg("integrate"),
          py::arg("dt"), "tau of this tick; integrate the tangential integral when True.")
      .def("set_gains", [](PyImpedance& s, const ImpedanceGains& g) { s.controller.setGains(g); },
           py::arg("gains"))
      .def_property_readonly("gains", [](const PyImpedance& s) { return s.controller.gains(); })
      .def_property_readonly("n", [](const PyImpedance& s) { return s.model.n(); })
      .def_property_readonly("integral",
                             [](const PyImpedance& s) { return s.controller.integral(); })
      .def("reset_integral", [](PyImpedance& s) { s.controller.resetIntegral(); })
      .def_property_readonly("tip", [](const PyImpedance& s) { return s.controller.tip(); })
      .def_property_readonly("tip_velocity",
                             [](const PyImpedance& s) { return s.controller.tipVelocity(); })
      .def_property_readonly("cartesian_force",
                             [](const PyImpedance& s) { return s.controller.cartesianForce(); })
      .def_property_readonly("null_space_torque", [](const PyImpedance& s) {
        return Eigen::VectorXd(s.controller.nullSpaceTorque());
      });
}

}  // namespace softarm
