// Columns of a run's bulk messages (softarm.logs.read_log): the plant's states
// and the valve commands, one per tick each — most of a log — decoded with the
// lcm-gen C++ types into arrays. Decoding them one by one through the generated
// Python classes was most of the time of evaluating a run (a 12 s run has 24k
// of them); here it is ~1 µs each. The Python classes remain the reference
// (tests/python/test_log_columns.py compares every field).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <vector>

#include "softarm/plant_state_t.hpp"
#include "softarm/valve_command_t.hpp"

namespace py = pybind11;

namespace softarm {
namespace {

// The payload at `index` as (pointer, size); TypeError for anything but bytes.
std::pair<const char*, int> payloadAt(const py::list& payloads, size_t index, const char* what) {
  const py::handle item = payloads[index];
  if (!PyBytes_Check(item.ptr())) {
    throw py::type_error(std::string(what) + "[" + std::to_string(index) + "]: must be bytes");
  }
  return {PyBytes_AS_STRING(item.ptr()), static_cast<int>(PyBytes_GET_SIZE(item.ptr()))};
}

template <typename Message>
void decodeAt(Message& out, const py::list& payloads, size_t index, const char* what) {
  const auto [data, size] = payloadAt(payloads, index, what);
  if (out.decode(data, 0, size) != size) {
    throw py::value_error(std::string(what) + "[" + std::to_string(index) + "]: does not decode as " +
                          Message::getTypeName() + " (" + std::to_string(size) + " bytes)");
  }
}

// A (count,) array. The shape is spelt out: a braced {count} may pick a
// constructor that takes it for the strides, and gives stride 0.
template <typename T>
py::array_t<T> column(size_t count) {
  return py::array_t<T>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(count)});
}

// A (count, width) float64 array.
py::array_t<double> doubles(size_t count, size_t width) {
  return py::array_t<double>(std::vector<py::ssize_t>{static_cast<py::ssize_t>(count), static_cast<py::ssize_t>(width)});
}

// A count field of message `what`[index] must be `expected`: a run has one arm.
// whose: where the expected count comes from, for the message.
void requireWidth(const char* what, size_t index, const char* field, int32_t got, int32_t expected,
                  const char* whose) {
  if (got != expected) {
    throw py::value_error(std::string(what) + "[" + std::to_string(index) + "]." + field + ": " +
                          std::to_string(got) + whose + std::to_string(expected));
  }
}

py::dict plantStates(const py::list& payloads) {
  const size_t count = payloads.size();
  plant_state_t m;
  int32_t n = 0, chambers = 0;
  if (count > 0) {
    decodeAt(m, payloads, 0, "plant_state");
    n = m.num_segments;
    chambers = m.num_chambers;
  }
  py::array_t<int64_t> utime = column<int64_t>(count), seq = column<int64_t>(count);
  py::array_t<bool> in_contact = column<bool>(count);
  py::array_t<double> q = doubles(count, n), dq = doubles(count, n), tip = doubles(count, 3),
                      force = doubles(count, 2), penetration = column<double>(count),
                      pressures = doubles(count, chambers);
  auto u = utime.mutable_unchecked<1>(), s = seq.mutable_unchecked<1>();
  auto c = in_contact.mutable_unchecked<1>();
  auto qa = q.mutable_unchecked<2>(), dqa = dq.mutable_unchecked<2>(), ta = tip.mutable_unchecked<2>(),
       fa = force.mutable_unchecked<2>(), pa = pressures.mutable_unchecked<2>();
  auto pen = penetration.mutable_unchecked<1>();
  for (size_t k = 0; k < count; ++k) {
    if (k > 0) decodeAt(m, payloads, k, "plant_state");
    requireWidth("plant_state", k, "num_segments", m.num_segments, n, ", the first state has ");
    requireWidth("plant_state", k, "num_chambers", m.num_chambers, chambers, ", the first state has ");
    const auto i = static_cast<py::ssize_t>(k);
    u(i) = m.utime;
    s(i) = m.seq;
    for (int32_t j = 0; j < n; ++j) {
      qa(i, j) = m.q[static_cast<size_t>(j)];
      dqa(i, j) = m.dq[static_cast<size_t>(j)];
    }
    for (int j = 0; j < 3; ++j) ta(i, j) = m.tip[j];
    for (int j = 0; j < 2; ++j) fa(i, j) = m.contact_force[j];
    c(i) = m.in_contact != 0;
    pen(i) = m.penetration;
    for (int32_t j = 0; j < chambers; ++j) pa(i, j) = m.pressures[static_cast<size_t>(j)];
  }
  py::dict d;
  d["num_segments"] = n;
  d["num_chambers"] = chambers;
  d["utime"] = utime;
  d["seq"] = seq;
  d["q"] = q;
  d["dq"] = dq;
  d["tip"] = tip;
  d["contact_force"] = force;
  d["in_contact"] = in_contact;
  d["penetration"] = penetration;
  d["pressures"] = pressures;
  return d;
}

// Valve commands of one arm: `chambers` pressures each (a command with another
// count is a ValueError naming it).
py::dict valveCommands(const py::list& payloads, int32_t chambers) {
  const size_t count = payloads.size();
  valve_command_t m;
  py::array_t<int64_t> utime = column<int64_t>(count), seq = column<int64_t>(count),
                       mocap_utime = column<int64_t>(count);
  py::array_t<int8_t> mode = column<int8_t>(count);
  py::array_t<double> pressures = doubles(count, static_cast<size_t>(chambers));
  auto u = utime.mutable_unchecked<1>(), s = seq.mutable_unchecked<1>(), mu = mocap_utime.mutable_unchecked<1>();
  auto mo = mode.mutable_unchecked<1>();
  auto pa = pressures.mutable_unchecked<2>();
  for (size_t k = 0; k < count; ++k) {
    decodeAt(m, payloads, k, "valve_command");
    requireWidth("valve_command", k, "num_chambers", m.num_chambers, chambers, ", expected ");
    const auto i = static_cast<py::ssize_t>(k);
    u(i) = m.utime;
    s(i) = m.seq;
    mo(i) = m.mode;
    mu(i) = m.mocap_utime;
    for (int32_t j = 0; j < chambers; ++j) pa(i, j) = m.pressures[static_cast<size_t>(j)];
  }
  py::dict d;
  d["utime"] = utime;
  d["seq"] = seq;
  d["mode"] = mode;
  d["pressures"] = pressures;
  d["mocap_utime"] = mocap_utime;
  return d;
}

}  // namespace

void bindLogColumns(py::module_& m) {
  m.def("plant_state_columns", &plantStates, py::arg("payloads"),
        R"doc(Encoded plant_state_t messages (a list of bytes) as columns: a dict of
arrays utime, seq (int64), q, dq (K, n), tip (K, 3), contact_force (K, 2), in_contact
(bool), penetration, pressures (K, 2n), and num_segments, num_chambers. ValueError
naming the message that does not decode or has another arm's sizes than the first.)doc");
  m.def("valve_command_columns", &valveCommands, py::arg("payloads"), py::arg("num_chambers"),
        R"doc(Encoded valve_command_t messages (a list of bytes) as columns: utime, seq,
mocap_utime (int64), mode (int8), pressures (K, num_chambers). ValueError naming the
message that does not decode or has another number of chambers.)doc");
}

}  // namespace softarm
