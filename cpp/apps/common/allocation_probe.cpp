#include "allocation_probe.hpp"

#include <dlfcn.h>

namespace softarm::apps {

AllocationProbe::AllocationProbe() {
  count_ = reinterpret_cast<CountFunction>(::dlsym(RTLD_DEFAULT, kAllocationCountSymbol));
}

}  // namespace softarm::apps
