#include "plant_outputs.hpp"

#include <cerrno>
#include <cstring>

namespace softarm::plant_app {

MessageSink::MessageSink(const std::string& prefix, lcm::LCM* lcm, const std::string& log_path,
                         const std::string& csv_path, int n)
    : MessageOut(prefix), lcm_(lcm) {
  if (!log_path.empty()) {
    log_ = std::make_unique<EventLogWriter>(log_path);
  }
  if (!csv_path.empty()) {
    csv_ = std::fopen(csv_path.c_str(), "w");
    if (csv_ == nullptr) {
      throw std::runtime_error(csv_path + ": cannot create the CSV file: " + std::strerror(errno));
    }
    std::fprintf(csv_, "t");
    for (int i = 1; i <= n; ++i) std::fprintf(csv_, ",q%d", i);
    for (int i = 1; i <= n; ++i) std::fprintf(csv_, ",dq%d", i);
    std::fprintf(csv_, ",tip_x,tip_y,tip_theta,force_x,force_y,tip_force_x,tip_force_y,in_contact,"
                       "penetration");
    for (int i = 1; i <= n; ++i) std::fprintf(csv_, ",p%da,p%db", i, i);
    for (int i = 1; i <= n; ++i) std::fprintf(csv_, ",u%da,u%db", i, i);
    std::fprintf(csv_, "\n");
  }
}

MessageSink::~MessageSink() {
  // A run that ended on an error still puts on the bus what it held (the
  // plant's own log has it already); a failing bus cannot make it worse.
  try {
    attachLink(nullptr);
  } catch (const std::exception&) {
  }
  if (csv_ != nullptr) std::fclose(csv_);
}

void MessageSink::publish(const std::string& name, const uint8_t* data, int size) {
  if (lcm_ != nullptr && lcm_->publish(name, data, static_cast<unsigned>(size)) != 0) {
    throw std::runtime_error("cannot publish on " + name);
  }
}

void MessageSink::deliver(Channel c, const uint8_t* data, int size, int64_t log_utime, bool publish_it,
                          bool log) {
  const std::string& name = channel(c);
  if (publish_it && link_ == nullptr) {
    publish(name, data, size);
  } else if (publish_it) {
    const bool for_controller = c == Channel::kSimClock || c == Channel::kMocap || c == Channel::kContact;
    if (for_controller && linkGood() && !link_->send(name, data, static_cast<size_t>(size))) {
      link_error_ = link_->errorText();
    }
    BusPublisher::Message& m = held_.next();
    m.channel = &name;
    m.bytes.assign(data, data + size);
  }
  if (log_ && log) log_->write(name, log_utime, data, size);
}

void MessageSink::flushBus() {
  if (publisher_) {
    publisher_->post(held_);
    return;
  }
  for (size_t i = 0; i < held_.count; ++i) {
    const BusPublisher::Message& m = held_.messages[i];
    publish(*m.channel, m.bytes.data(), static_cast<int>(m.bytes.size()));
  }
  held_.count = 0;
}

void MessageSink::attachLink(apps::SimLink* link) {
  if (link != nullptr) {
    if (!publisher_ && lcm_ != nullptr) publisher_ = std::make_unique<BusPublisher>(*lcm_);
  } else if (publisher_) {
    flushBus();
    publisher_->drain();
    publisher_.reset();
  }
  link_ = link;
}

void MessageSink::csvRow(const plant::PlantTruth& t) {
  if (csv_ == nullptr) return;
  // %.17g round-trips every double, so equal runs give byte-equal files.
  std::fprintf(csv_, "%.17g", static_cast<double>(t.t_ns) * 1e-9);
  for (Eigen::Index i = 0; i < t.q.size(); ++i) std::fprintf(csv_, ",%.17g", t.q[i]);
  for (Eigen::Index i = 0; i < t.dq.size(); ++i) std::fprintf(csv_, ",%.17g", t.dq[i]);
  std::fprintf(csv_, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%.17g", t.tip[0], t.tip[1],
               t.tip[2], t.contact_force[0], t.contact_force[1], t.tip_contact_force[0],
               t.tip_contact_force[1], t.in_contact ? 1 : 0, t.penetration);
  for (Eigen::Index j = 0; j < t.pressures.size(); ++j) std::fprintf(csv_, ",%.17g", t.pressures[j]);
  for (Eigen::Index j = 0; j < t.commands.size(); ++j) std::fprintf(csv_, ",%.17g", t.commands[j]);
  std::fprintf(csv_, "\n");
}

void MessageSink::flush() {
  if (csv_ != nullptr) std::fflush(csv_);
}

}  // namespace softarm::plant_app
