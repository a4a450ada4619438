// softarm.MocapEstimator: the C++ mocap state estimator (SPEC 3).
//
// A frame is passed as arrays rather than as bound structs:
//   ingest(utime, ids (k,), positions (k, 3), orientations (k, 4) [w, x, y, z],
//          tracked (k,) = all True)
// The arrays may hold NaN or infinity (that is what the estimator rejects and
// counts); shapes and dtypes are checked and raise ValueError naming the
// argument. The frame is copied into one MocapFrame owned by the wrapper, so
// repeated calls with the same body count reuse its storage.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "softarm/mocap_estimator.hpp"
#include "mocap_args.hpp"
#include "softarm/model.hpp"

namespace py = pybind11;

namespace softarm {
namespace {

using py_args::DoubleArray;
using py_args::rowsOf;

RobotPlane planeFrom(const std::string& name) {
  if (name == "xy") return RobotPlane::kXY;
  if (name == "yz") return RobotPlane::kYZ;
  if (name == "zx") return RobotPlane::kZX;
  throw py::value_error("plane: must be one of xy, yz, zx, got '" + name + "'");
}

struct PyEstimator {
  PyEstimator(int n, const EstimatorConfig& c) : estimator(n, c) {
    frame.bodies.reserve(static_cast<size_t>(n) + 1);
  }

  bool ingest(int64_t utime, const py::object& ids, const py::object& positions,
              const py::object& orientations, const py::object& tracked) {
    py_args::fillMocapFrame(frame, utime, ids, positions, orientations, tracked);
    return estimator.ingest(frame);
  }

  MocapEstimator estimator;
  MocapFrame frame;
};

}  // namespace

void bindEstimator(py::module_& m) {
  py::enum_<MocapRejection>(m, "MocapRejection", "Why a mocap frame (or body) was not used.")
      .value("UNTRACKED_BODY", MocapRejection::kUntrackedBody)
      .value("NON_FINITE", MocapRejection::kNonFinite)
      .value("NON_UNIT_QUATERNION", MocapRejection::kNonUnitQuaternion)
      .value("TIME_BACKWARDS", MocapRejection::kTimeBackwards)
      .value("MISSING_BODY", MocapRejection::kMissingBody)
      .value("UNKNOWN_BODY", MocapRejection::kUnknownBody)
      .def_property_readonly("label", [](MocapRejection r) { return toString(r); });

  py::class_<PyEstimator>(m, "MocapEstimator", R"doc(
Curvature state estimator from mocap frames (SPEC 3): projection onto the robot
plane, q_i = wrap(theta_i - theta_{i-1}) unwrapped over time, one constant-
acceleration Kalman filter per segment.

body_ids: n+1 mocap ids of frames 0..n (body_ids[0] = -1: base untracked, pose
from base_pose). plane: "xy", "yz" or "zx". Times are integer microseconds.)doc")
      .def(py::init([](int n, const std::vector<int32_t>& body_ids, const py::object& base_pose,
                       const std::string& plane, double quaternion_tolerance,
                       double measurement_noise, double process_noise,
                       double initial_velocity_sigma, double initial_acceleration_sigma) {
             EstimatorConfig c;
             c.body_ids = body_ids;
             const DoubleArray b = rowsOf(base_pose, 3, -1, "base_pose");
             c.base_pose = Eigen::Vector3d(b.at(0), b.at(1), b.at(2));
             c.plane = planeFrom(plane);
             c.quaternion_tolerance = quaternion_tolerance;
             c.measurement_noise = measurement_noise;
             c.process_noise = process_noise;
             c.initial_velocity_sigma = initial_velocity_sigma;
             c.initial_acceleration_sigma = initial_acceleration_sigma;
             return new PyEstimator(n, c);  // InvalidParameter → ValueError naming the field
           }),
           py::arg("n"), py::arg("body_ids"), py::arg("base_pose") = py::make_tuple(0.0, 0.0, 0.0),
           py::arg("plane") = "xy",
           py::arg("quaternion_tolerance") = EstimatorConfig{}.quaternion_tolerance,
           py::arg("measurement_noise") = EstimatorConfig{}.measurement_noise,
           py::arg("process_noise") = EstimatorConfig{}.process_noise,
           py::arg("initial_velocity_sigma") = EstimatorConfig{}.initial_velocity_sigma,
           py::arg("initial_acceleration_sigma") = EstimatorConfig{}.initial_acceleration_sigma)
      .def_static(
          "from_config",
          [](const std::string& path, int n) {
            return new PyEstimator(n, loadEstimatorConfig(path, n));
          },
          py::arg("path"), py::arg("n"),
          "Estimator from the controller.estimator section of a YAML config (ConfigError naming "
          "the key).")
      .def("ingest", &PyEstimator::ingest, py::arg("utime"), py::arg("ids"), py::arg("positions"),
           py::arg("orientations"), py::arg("tracked") = py::none(),
           "Offers one frame; True if accepted, False if rejected (counted, state untouched).")
      .def("estimate", [](PyEstimator& s, int64_t now) { s.estimator.estimate(now); },
           py::arg("now_utime"), "q, dq <- the filter state predicted to now_utime.")
      .def("reset", [](PyEstimator& s) { s.estimator.reset(); },
           "Forget the state (counters kept).")
      .def_property_readonly("n", [](const PyEstimator& s) { return s.estimator.n(); })
      .def_property_readonly("q",
                             [](const PyEstimator& s) { return Eigen::VectorXd(s.estimator.q()); })
      .def_property_readonly("dq",
                             [](const PyEstimator& s) { return Eigen::VectorXd(s.estimator.dq()); })
      .def_property_readonly(
          "measured_q",
          [](const PyEstimator& s) { return Eigen::VectorXd(s.estimator.measuredQ()); },
          "Last accepted measurement of q (unwrapped).")
      .def_property_readonly("initialized",
                             [](const PyEstimator& s) { return s.estimator.initialized(); })
      .def_property_readonly("last_frame_utime",
                             [](const PyEstimator& s) { return s.estimator.lastFrameUtime(); })
      .def_property_readonly("accepted",
                             [](const PyEstimator& s) { return s.estimator.accepted(); })
      .def_property_readonly("rejected_total",
                             [](const PyEstimator& s) { return s.estimator.rejectedTotal(); })
      .def("rejected",
           [](const PyEstimator& s, MocapRejection r) { return s.estimator.rejected(r); },
           py::arg("reason"))
      .def(
          "rejection_counts",
          [](const PyEstimator& s) {
            py::dict d;
            for (int r = 0; r < static_cast<int>(MocapRejection::kCount); ++r) {
              const auto reason = static_cast<MocapRejection>(r);
              d[toString(reason)] = s.estimator.rejected(reason);
            }
            return d;
          },
          "{label: count} for every reason, e.g. {'untracked_body': 0, ...}.")
      .def(
          "filter_state",
          [](const PyEstimator& s, int i) {
            if (i < 0 || i >= s.estimator.n()) throw py::index_error("segment out of range");
            return Eigen::Vector3d(s.estimator.filterState(i));
          },
          py::arg("segment"), "(3,) [q, dq, ddq] of a segment's filter at last_frame_utime.")
      .def(
          "filter_covariance",
          [](const PyEstimator& s, int i) {
            if (i < 0 || i >= s.estimator.n()) throw py::index_error("segment out of range");
            return Eigen::Matrix3d(s.estimator.filterCovariance(i));
          },
          py::arg("segment"), "(3, 3) covariance of a segment's filter at last_frame_utime.")
      .def("__repr__", [](const PyEstimator& s) {
        return "<softarm.MocapEstimator n=" + std::to_string(s.estimator.n()) + ">";
      });
}

}  // namespace softarm
