// The ISA a call runs: Isa::Auto resolved, and an ISA the CPU lacks refused.
#pragma once

#include "batchtex/isa.h"

namespace batchtex::base {

// Isa::Auto -> active_isa(); throws Error ("<what>ISA x is not supported by this CPU
// (best: y)") when `requested` is above detected_isa().
Isa checked_isa(Isa requested, const char* what = "");

}  // namespace batchtex::base
