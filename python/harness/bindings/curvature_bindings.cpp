// softarm.CurvatureReference, CurvatureController, TorqueFilter and
// PressureMapping: the curvature law and the actuation chain of SPEC 3, the
// very code the daemon runs.
//
// The controller keeps its own copy of the nominal Model (taken from a
// softarm.Model when it is constructed) with its own Data workspace, so a
// closed-loop test can integrate a different "true" plant Model beside it.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "model_args.hpp"
#include "numpy_args.hpp"
#include "softarm/curvature_controller.hpp"
#include "softarm/curvature_reference.hpp"
#include "softarm/dynamics.hpp"
#include "softarm/model.hpp"
#include "softarm/pressure_mapping.hpp"
#include "softarm/torque_filter.hpp"

namespace py = pybind11;
using softarm::py_args::vector;

namespace softarm {
namespace {

// One number for every segment, or one per segment (finite either way).
Eigen::VectorXd perSegment(const py::object& obj, Eigen::Index n, const char* name) {
  if (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj)) {
    Eigen::VectorXd v = Eigen::VectorXd::Constant(n, obj.cast<double>());
    py_args::requireFinite(v.data(), 1, name);
    return v;
  }
  return vector(obj, n, name);
}

// As perSegment, but +inf passes ("no clamp" for integral limits); the C++
// constructor rejects NaN and negative values by name.
Eigen::VectorXd perSegmentLimit(const py::object& obj, Eigen::Index n, const char* name) {
  if (py::isinstance<py::float_>(obj) || py::isinstance<py::int_>(obj)) {
    return Eigen::VectorXd::Constant(n, obj.cast<double>());
  }
  auto a = py_args::asArray(obj, name);
  if (a.ndim() != 1 || a.shape(0) != n) {
    throw py::value_error(std::string(name) + ": must be a number or a 1-D array of length " +
                          std::to_string(n));
  }
  return Eigen::Map<const Eigen::VectorXd>(a.data(), n);
}


struct PyCurvatureController {
  PyCurvatureController(const ModelParameters& p, const CurvatureGains& g)
      : model(p), data(model), controller(model.n(), g) {}
  Model model;
  Data data;
  CurvatureController controller;
  Eigen::VectorXd q(const py::object& o, const char* name) const {
    return vector(o, model.n(), name);
  }
};

int segmentIndex(int i, int n) {
  if (i < 0 || i >= n) {
    throw py::index_error("i: segment index must be in [0, " + std::to_string(n) + "), got " +
                          std::to_string(i));
  }
  return i;
}

py::tuple evaluate(const CurvatureReference& r, double t) {
  Eigen::VectorXd q(r.n()), dq(r.n()), ddq(r.n());
  r.evaluate(t, q, dq, ddq);
  return py::make_tuple(q, dq, ddq);
}

}  // namespace

void bindCurvature(py::module_& m) {
  py::class_<CurvatureReference>(m, "CurvatureReference", R"doc(
Reference trajectory q̄(t), q̄̇(t), q̄̈(t) for curvature control (SPEC 3).

Build with CurvatureReference.constant(q), .cosine(n, offset, amplitude, period)
(the paper's q̄_i = π/20 − π/24 cos(2πt/3) by default) or .sampled(times, values)
(values: (samples, n), linear interpolation, ends held).)doc")
      .def_static(
          "constant",
          [](const py::object& q) { return CurvatureReference::constant(vector(q, -1, "q")); },
          py::arg("q"))
      .def_static(
          "cosine",
          [](const py::object& n_or_offset, const py::object& offset, const py::object& amplitude,
             double period) {
            // cosine(n, offset, amplitude, period) with scalars, or with
            // per-segment arrays for offset and amplitude (n then their length).
            if (py::isinstance<py::int_>(n_or_offset)) {
              const int n = n_or_offset.cast<int>();
              if (n < 1) throw py::value_error("n: needs at least one segment");
              return CurvatureReference::cosine(perSegment(offset, n, "offset"),
                                                perSegment(amplitude, n, "amplitude"), period);
            }
            const Eigen::VectorXd o = vector(n_or_offset, -1, "offset");
            return CurvatureReference::cosine(o, perSegment(amplitude, o.size(), "amplitude"),
                                              period);
          },
          py::arg("n"), py::arg("offset") = CurvatureReference::kPi / 20.0,
          py::arg("amplitude") = CurvatureReference::kPi / 24.0, py::arg("period") = 3.0,
          "q̄_i(t) = offset_i − amplitude_i cos(2πt/period); n may be an offset array.")
      .def_static(
          "sampled",
          [](const py::object& times, const py::object& values) {
            const Eigen::VectorXd t = vector(times, -1, "times");
            auto a = py_args::asArray(values, "values");
            if (a.ndim() != 2) throw py::value_error("values: must be 2-D (samples, segments)");
            py_args::requireFinite(a.data(), a.size(), "values");
            using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
            const Eigen::MatrixXd v = Eigen::Map<const RowMajor>(a.data(), a.shape(0), a.shape(1));
            return CurvatureReference::sampled(t, v);
          },
          py::arg("times"), py::arg("values"))
      .def_property_readonly("n", &CurvatureReference::n)
      .def_property_readonly("kind",
                             [](const CurvatureReference& r) {
                               switch (r.kind()) {
                                 case CurvatureReference::Kind::kConstant:
                                   return "constant";
                                 case CurvatureReference::Kind::kCosine:
                                   return "cosine";
                                 case CurvatureReference::Kind::kSampled:
                                   break;
                               }
                               return "sampled";
                             })
      .def_property_readonly("start_time", &CurvatureReference::startTime)
      .def_property_readonly("end_time", &CurvatureReference::endTime)
      .def("evaluate", &evaluate, py::arg("t"), "(q̄, q̄̇, q̄̈) at time t.");

  py::class_<PyCurvatureController>(m, "CurvatureController", R"doc(
Curvature control, notes Fig. 7:
τ = K q̄ + D q̄̇ + C(q, q̇) q̄̇ + B(q) q̄̈ + G(q) + I_q ∫(q̄ − q) dt.

`model` is the controller's nominal softarm.Model (its parameters are copied).
integral_gain (I_q, N·m/(rad·s)) and integral_limit (clamp of the integral
state, rad·s) are one number or one per segment.)doc")
      .def(py::init([](const py::object& model, const py::object& integral_gain,
                       const py::object& integral_limit) {
             const ModelParameters p = py_args::modelParametersOf(model);
             const Eigen::Index n = p.lengths.size();
             CurvatureGains g{perSegment(integral_gain, n, "integral_gain"),
                              perSegmentLimit(integral_limit, n, "integral_limit")};
             return new PyCurvatureController(p, g);
           }),
           py::arg("model"), py::arg("integral_gain"), py::arg("integral_limit"))
      .def_property_readonly("n", [](const PyCurvatureController& s) { return s.model.n(); })
      .def_property_readonly("integral_gain",
                             [](const PyCurvatureController& s) {
                               return s.controller.gains().integral_gain;
                             })
      .def_property_readonly("integral_limit",
                             [](const PyCurvatureController& s) {
                               return s.controller.gains().integral_limit;
                             })
      .def(
          "compute",
          [](PyCurvatureController& s, const py::object& q, const py::object& dq,
             const py::object& q_ref, const py::object& dq_ref, const py::object& ddq_ref,
             bool integrate, double dt) {
            return Eigen::VectorXd(s.controller.compute(
                s.model, s.data, s.q(q, "q"), s.q(dq, "dq"), s.q(q_ref, "q_ref"),
                s.q(dq_ref, "dq_ref"), s.q(ddq_ref, "ddq_ref"), integrate, dt));
          },
          py::arg("q"), py::arg("dq"), py::arg("q_ref"), py::arg("dq_ref"), py::arg("ddq_ref"),
          py::arg("integrate") = true, py::arg("dt") = 0.001,
          "τ; with integrate the integral first advances by (q̄ − q) dt and is clamped.")
      .def_property_readonly(
          "integral", [](const PyCurvatureController& s) { return s.controller.integral(); })
      .def(
          "set_integral",
          [](PyCurvatureController& s, const py::object& v) {
            s.controller.setIntegral(s.q(v, "integral"));
          },
          py::arg("integral"), "Sets the integral state (clamped to the limits).")
      .def("reset_integral", [](PyCurvatureController& s) { s.controller.resetIntegral(); })
      .def("__repr__", [](const PyCurvatureController& s) {
        return "<softarm.CurvatureController n=" + std::to_string(s.model.n()) + ">";
      });

  py::class_<TorqueFilter>(m, "TorqueFilter", R"doc(
Second-order low-pass per segment, ÿ + 2ζω_n ẏ + ω_n² y = ω_n² u, discretised
exactly (zero-order hold) at the period dt. omega_n and zeta: one number or
one per segment (n is then their length, or pass n=).)doc")
      .def(py::init([](const py::object& omega_n, const py::object& zeta, double dt,
                       const py::object& n_obj) {
             Eigen::Index n = n_obj.is_none() ? -1 : n_obj.cast<Eigen::Index>();
             if (n < 0) {
               const bool w_scalar =
                   py::isinstance<py::float_>(omega_n) || py::isinstance<py::int_>(omega_n);
               const bool z_scalar =
                   py::isinstance<py::float_>(zeta) || py::isinstance<py::int_>(zeta);
               if (!w_scalar) {
                 n = vector(omega_n, -1, "omega_n").size();
               } else if (!z_scalar) {
                 n = vector(zeta, -1, "zeta").size();
               } else {
                 throw py::value_error("n: is required when omega_n and zeta are both numbers");
               }
             }
             return new TorqueFilter(perSegment(omega_n, n, "omega_n"),
                                     perSegment(zeta, n, "zeta"), dt);
           }),
           py::arg("omega_n"), py::arg("zeta"), py::arg("dt"), py::arg("n") = py::none())
      .def_property_readonly("n", &TorqueFilter::n)
      .def_property_readonly("dt", &TorqueFilter::dt)
      .def_property_readonly("omega_n", &TorqueFilter::omegaN)
      .def_property_readonly("zeta", &TorqueFilter::zeta)
      .def(
          "step",
          [](TorqueFilter& f, const py::object& u) {
            return Eigen::VectorXd(f.step(vector(u, f.n(), "u")));
          },
          py::arg("u"), "y at the next sample, u held over the period.")
      .def(
          "reset", [](TorqueFilter& f, const py::object& y0) { f.reset(vector(y0, f.n(), "y0")); },
          py::arg("y0"), "y = y0, ẏ = 0.")
      .def_property_readonly("output", [](const TorqueFilter& f) { return f.output(); })
      .def_property_readonly("output_rate", [](const TorqueFilter& f) { return f.outputRate(); })
      .def(
          "discrete_a",
          [](const TorqueFilter& f, int i) { return f.discreteA(segmentIndex(i, f.n())); },
          py::arg("i"), "(2, 2) A_d of segment i.")
      .def(
          "discrete_b",
          [](const TorqueFilter& f, int i) { return f.discreteB(segmentIndex(i, f.n())); },
          py::arg("i"), "(2,) b_d of segment i.");

  py::class_<PressureMapping>(m, "PressureMapping", R"doc(
Torque → chamber pressures [kPa] (SPEC 3): τ_i = α_i (p_a − p_b), p_a/b =
p_bias ± τ_i/(2α_i), shifted into [p_min, p_max] keeping the differential,
differential clamped (saturated) beyond p_max − p_min, optional slew limit
[kPa/s]. Pressures are laid out [p_1a, p_1b, p_2a, p_2b, ...].)doc")
      .def(py::init([](const py::object& alpha, double dt, double p_bias, double p_min,
                       double p_max, double slew_rate) {
             PressureLimits l;
             l.alpha = vector(alpha, -1, "alpha");
             l.p_bias = p_bias;
             l.p_min = p_min;
             l.p_max = p_max;
             l.slew_rate = slew_rate;
             return new PressureMapping(l, dt);
           }),
           py::arg("alpha"), py::arg("dt"), py::arg("p_bias") = 50.0, py::arg("p_min") = 0.0,
           py::arg("p_max") = 150.0, py::arg("slew_rate") = 0.0)
      .def_property_readonly("n", &PressureMapping::n)
      .def_property_readonly("alpha", [](const PressureMapping& p) { return p.limits().alpha; })
      .def_property_readonly("p_bias", [](const PressureMapping& p) { return p.limits().p_bias; })
      .def_property_readonly("p_min", [](const PressureMapping& p) { return p.limits().p_min; })
      .def_property_readonly("p_max", [](const PressureMapping& p) { return p.limits().p_max; })
      .def_property_readonly("slew_rate",
                             [](const PressureMapping& p) { return p.limits().slew_rate; })
      .def(
          "map",
          [](PressureMapping& p, const py::object& tau) {
            return Eigen::VectorXd(p.map(vector(tau, p.n(), "tau")));
          },
          py::arg("tau"), "(2n,) chamber pressures for the torques τ.")
      .def(
          "pass_through",
          [](PressureMapping& p, const py::object& pressures) {
            return Eigen::VectorXd(p.passThrough(vector(pressures, 2 * p.n(), "pressures")));
          },
          py::arg("pressures"), "Direct chamber pressures through the limits and slew limit.")
      .def_property_readonly("pressures", [](const PressureMapping& p) { return p.pressures(); })
      .def_property_readonly("saturated",
                             [](const PressureMapping& p) {
                               return Eigen::Array<bool, Eigen::Dynamic, 1>(p.saturated());
                             })
      .def_property_readonly("any_saturated", &PressureMapping::anySaturated)
      .def(
          "torque_from_pressures",
          [](const PressureMapping& p, const py::object& pressures) {
            Eigen::VectorXd tau(p.n());
            p.torqueFromPressures(vector(pressures, 2 * p.n(), "pressures"), tau);
            return tau;
          },
          py::arg("pressures"), "τ_i = α_i (p_2i − p_2i+1).")
      .def(
          "max_torque",
          [](const PressureMapping& p, int i) { return p.maxTorque(segmentIndex(i, p.n())); },
          py::arg("i"))
      .def(
          "reset",
          [](PressureMapping& p, const py::object& pressures) {
            p.reset(vector(pressures, 2 * p.n(), "pressures"));
          },
          py::arg("pressures"), "Slew-limiter state (clamped into the limits).");
}

}  // namespace softarm
