// Commissioning (SPEC 11, 12): a real arm's closed loop is allowed only while a
// passing commissioning record (written by `softarm commission`) matches the
// controller config it was made for. A swapped chamber pair is positive
// feedback; the record is the evidence that the wiring was checked.
//
// The hash identifies the config by content: the controller config file's
// bytes followed by its robot file's bytes (robot_file, relative to the
// config's directory, when the config names one). Any edit to either needs a
// new record. It is FNV-1a 64 — a change detector, not a signature.
#pragma once

#include <string>

namespace softarm {

// "fnv1a64:<16 hex digits>" of the config (and its robot file). ConfigError
// naming the file when it cannot be read.
std::string configHash(const std::string& controller_config_path);

// Why the record at record_path does not permit closed loop for the config
// ("" when it does): missing, unreadable, failed (with its first failing
// chamber's reason), or made for another config (hash mismatch).
std::string commissioningProblem(const std::string& record_path, const std::string& controller_config_path);

}  // namespace softarm
