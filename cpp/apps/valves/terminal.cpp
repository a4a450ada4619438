#include "terminal.hpp"

#include "festo_cpx_terminal.hpp"
#include "festo_vtem_terminal.hpp"
#include "generic_terminal.hpp"

namespace softarm::valves {

std::unique_ptr<Terminal> makeTerminal(const TerminalConfig& config, int valves, ModbusLink& link) {
  switch (config.profile) {
    case Profile::kFestoCpx: return std::make_unique<FestoCpxTerminal>(config.festo_cpx, valves, link);
    case Profile::kFestoVtem: return std::make_unique<FestoVtemTerminal>(config.festo_vtem, valves, link);
    case Profile::kGeneric: return std::make_unique<GenericTerminal>(config.generic, valves, link);
  }
  return nullptr;
}

}  // namespace softarm::valves
