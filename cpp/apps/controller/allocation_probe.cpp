#include "allocation_probe.hpp"

#include <dlfcn.h>

namespace softarm::daemon {

AllocationProbe::AllocationProbe() {
  count_ = reinterpret_cast<CountFunction>(::dlsym(RTLD_DEFAULT, kAllocationCountSymbol));
}

}  // namespace softarm::daemon
