#include "base/isa_check.h"

#include <string>

#include "batchtex/types.h"

namespace batchtex::base {

Isa checked_isa(Isa requested, const char* what) {
    const Isa isa = requested == Isa::Auto ? active_isa() : requested;
    if (int(isa) > int(detected_isa()))
        throw Error(std::string(what) + "ISA " + isa_name(isa) +
                    " is not supported by this CPU (best: " + isa_name(detected_isa()) + ")");
    return isa;
}

}  // namespace batchtex::base
