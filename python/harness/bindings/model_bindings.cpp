// softarm.Model: the C++ Model with its own Data workspace.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "model_args.hpp"
#include "numpy_args.hpp"
#include "softarm/articulated_body.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/kinematics.hpp"
#include "softarm/model.hpp"
#include "softarm/robot_config.hpp"

namespace py = pybind11;
using softarm::py_args::vector;

namespace softarm {
namespace {

// Python owns model and workspace together; each call writes the workspace,
// so one PyModel must not be used from two threads at once (the GIL is held).
struct PyModel {
  explicit PyModel(const ModelParameters& p) : model(p), data(model) {}
  Model model;
  Data data;
  int n() const { return model.n(); }
  Eigen::VectorXd q(const py::object& o, const char* name) const { return vector(o, n(), name); }
};

Eigen::Vector2d force2(const py::object& o, const char* name) {
  if (o.is_none()) return Eigen::Vector2d::Zero();
  return vector(o, 2, name);
}

}  // namespace

ModelParameters py_args::modelParametersOf(const py::object& model) {
  if (!py::isinstance<PyModel>(model)) throw py::type_error("model: must be a softarm.Model");
  return model.cast<const PyModel&>().model.parameters();
}

void bindModel(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidParameter& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  m.def(
      "load_robot_config",
      [](const std::string& path) {
        const RobotConfig c = loadRobotConfig(path);
        py::dict d;
        d["segments"] = c.model.lengths.size();
        d["lengths"] = c.model.lengths;
        d["masses"] = c.model.masses;
        d["inertias"] = c.model.inertias;
        d["stiffness"] = c.model.stiffness;
        d["damping"] = c.model.damping;
        d["actuator_gain"] = c.actuator_gain;
        d["gravity"] = c.model.gravity;
        d["base"] = c.model.base;
        return d;
      },
      py::arg("path"), "The `robot` section of a config file, validated, as a dict of arrays.");

  py::class_<PyModel>(m, "Model", R"doc(
Planar piecewise-constant-curvature arm mapped to its augmented RPPR robot (SPEC 2).

All arrays are float64; q, dq have one entry per segment.)doc")
      .def(py::init([](const py::object& lengths, const py::object& masses,
                       const py::object& stiffness, const py::object& damping,
                       const py::object& gravity, const py::object& inertias,
                       const py::object& base) {
             ModelParameters p;
             p.lengths = vector(lengths, -1, "lengths");
             const auto n = p.lengths.size();
             p.masses = vector(masses, n, "masses");
             p.stiffness = vector(stiffness, n, "stiffness");
             p.damping = vector(damping, n, "damping");
             p.gravity = vector(gravity, 2, "gravity");
             p.inertias = inertias.is_none() ? Eigen::VectorXd::Zero(n)
                                             : vector(inertias, n, "inertias");
             p.base = vector(base, 3, "base");
             return new PyModel(p);
           }),
           py::arg("lengths"), py::arg("masses"), py::arg("stiffness"), py::arg("damping"),
           py::arg("gravity") = py::make_tuple(0.0, 0.0), py::arg("inertias") = py::none(),
           py::arg("base") = py::make_tuple(0.0, 0.0, 0.0))
      .def_static(
          "from_config",
          [](const std::string& path) { return new PyModel(loadRobotConfig(path).model); },
          py::arg("path"), "Model from the `robot` section of a YAML config file.")
      .def_property_readonly("n", &PyModel::n)
      .def_property_readonly("lengths", [](const PyModel& s) { return s.model.lengths(); })
      .def_property_readonly("masses", [](const PyModel& s) { return s.model.masses(); })
      .def_property_readonly("inertias", [](const PyModel& s) { return s.model.inertias(); })
      .def_property_readonly("gravity_vector", [](const PyModel& s) { return s.model.gravity(); })
      .def_property_readonly("base", [](const PyModel& s) { return s.model.base(); })
      .def("forward_kinematics",
           [](PyModel& s, const py::object& q) {
             return Eigen::MatrixX3d(forwardKinematics(s.model, s.data, s.q(q, "q")));
           },
           py::arg("q"), "(n+1, 3): [x, y, theta] of frames 0..n in the world plane.")
      .def("tip_position",
           [](PyModel& s, const py::object& q) {
             return Eigen::Vector2d(tipPosition(s.model, s.data, s.q(q, "q")));
           },
           py::arg("q"))
      .def("jacobian",
           [](PyModel& s, const py::object& q) {
             return Eigen::MatrixXd(tipJacobian(s.model, s.data, s.q(q, "q")));
           },
           py::arg("q"), "(2, n) end-effector position Jacobian J.")
      .def("jacobian_dot_times_velocity",
           [](PyModel& s, const py::object& q, const py::object& dq) {
             return Eigen::Vector2d(
                 tipJacobianDotTimesVelocity(s.model, s.data, s.q(q, "q"), s.q(dq, "dq")));
           },
           py::arg("q"), py::arg("dq"), "(2,) dJ/dt dq.")
      .def("mass_points",
           [](PyModel& s, const py::object& q) {
             return Eigen::MatrixXd(massPointPositions(s.model, s.data, s.q(q, "q")).transpose());
           },
           py::arg("q"), "(n, 2) positions of the mass points (chord midpoints).")
      .def("augmented_map",
           [](PyModel& s, const py::object& q) { return augmentedMap(s.model, s.q(q, "q")); },
           py::arg("q"), "(4n,) xi = m(q).")
      .def("augmented_jacobian",
           [](PyModel& s, const py::object& q) {
             return augmentedJacobian(s.model, s.q(q, "q"));
           },
           py::arg("q"), "(4n, n) J_m.")
      .def("augmented_jacobian_dot",
           [](PyModel& s, const py::object& q, const py::object& dq) {
             return augmentedJacobianDot(s.model, s.q(q, "q"), s.q(dq, "dq"));
           },
           py::arg("q"), py::arg("dq"), "(4n, n) dJ_m/dt.")
      .def("inertia",
           [](PyModel& s, const py::object& q) {
             return Eigen::MatrixXd(inertiaMatrix(s.model, s.data, s.q(q, "q")));
           },
           py::arg("q"), "(n, n) B(q).")
      .def("coriolis",
           [](PyModel& s, const py::object& q, const py::object& dq) {
             return Eigen::MatrixXd(coriolisMatrix(s.model, s.data, s.q(q, "q"), s.q(dq, "dq")));
           },
           py::arg("q"), py::arg("dq"), "(n, n) Christoffel-symbol C(q, dq).")
      .def("gravity",
           [](PyModel& s, const py::object& q) {
             return Eigen::VectorXd(gravityVector(s.model, s.data, s.q(q, "q")));
           },
           py::arg("q"), "(n,) G(q).")
      .def("stiffness", [](const PyModel& s) { return s.model.stiffnessMatrix(); }, "(n, n) K.")
      .def("damping", [](const PyModel& s) { return s.model.dampingMatrix(); }, "(n, n) D.")
      .def("bias_product",
           [](PyModel& s, const py::object& q, const py::object& dq, const py::object& v,
              const py::object& a) {
             return Eigen::VectorXd(biasProduct(s.model, s.data, s.q(q, "q"), s.q(dq, "dq"),
                                                s.q(v, "v"), s.q(a, "a")));
           },
           py::arg("q"), py::arg("dq"), py::arg("v"), py::arg("a"),
           "C(q, dq) v + B(q) a + G(q), computed in O(n) without forming B or C.")
      .def("jacobian_transpose_times",
           [](PyModel& s, const py::object& q, const py::object& f) {
             return Eigen::VectorXd(
                 jacobianTransposeTimes(s.model, s.data, s.q(q, "q"), vector(f, 2, "f")));
           },
           py::arg("q"), py::arg("f"), "J(q)^T f in O(n).")
      .def("forward_dynamics",
           [](PyModel& s, const py::object& q, const py::object& dq, const py::object& tau,
              const py::object& f_ext) {
             return Eigen::VectorXd(forwardDynamics(s.model, s.data, s.q(q, "q"), s.q(dq, "dq"),
                                                    s.q(tau, "tau"), force2(f_ext, "f_ext")));
           },
           py::arg("q"), py::arg("dq"), py::arg("tau"), py::arg("f_ext") = py::none(),
           "ddq of B ddq + (C + D) dq + G + K q = tau + J^T f_ext (B formed and factored).")
      .def("articulated_body_forward_dynamics",
           [](PyModel& s, const py::object& q, const py::object& dq, const py::object& tau,
              const py::object& f_ext) {
             return Eigen::VectorXd(articulatedBodyForwardDynamics(
                 s.model, s.data, s.q(q, "q"), s.q(dq, "dq"), s.q(tau, "tau"), force2(f_ext, "f_ext")));
           },
           py::arg("q"), py::arg("dq"), py::arg("tau"), py::arg("f_ext") = py::none(),
           "The same ddq in O(n) by the articulated-body recursion, B never formed.")
      .def("inverse_dynamics",
           [](PyModel& s, const py::object& q, const py::object& dq, const py::object& ddq,
              const py::object& f_ext) {
             return Eigen::VectorXd(inverseDynamics(s.model, s.data, s.q(q, "q"),
                                                    s.q(dq, "dq"), s.q(ddq, "ddq"),
                                                    force2(f_ext, "f_ext")));
           },
           py::arg("q"), py::arg("dq"), py::arg("ddq"), py::arg("f_ext") = py::none())
      .def("energy",
           [](PyModel& s, const py::object& q, const py::object& dq) {
             const Energy e = energy(s.model, s.data, s.q(q, "q"), s.q(dq, "dq"));
             return py::make_tuple(e.kinetic, e.potential);
           },
           py::arg("q"), py::arg("dq"), "(kinetic, potential incl. elastic).")
      .def("__repr__", [](const PyModel& s) {
        return "<softarm.Model n=" + std::to_string(s.n()) + ">";
      });
}

}  // namespace softarm
