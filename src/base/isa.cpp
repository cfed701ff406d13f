// The instruction sets: names, our own CPU detection, and the ISA a call runs. Compiled at
// the x86-64 baseline. The list of SIMD ISAs is the build's (cmake/isas.cmake).
#include "batchtex/isa.h"

#include <cstdlib>
#include <string>

#include "batchtex/types.h"

#include "base/isa_check.h"
#include "base/isa_cpu.h"

namespace batchtex {

namespace {

constexpr Isa kAllIsas[] = {Isa::Auto, Isa::Scalar,
#define BATCHTEX_ISA_ITEM(E, ns) Isa::E,
                            BATCHTEX_FOR_EACH_SIMD_ISA(BATCHTEX_ISA_ITEM)
#undef BATCHTEX_ISA_ITEM
};

// Whether this CPU runs isa and this build has its kernels, checked once: the check runs
// cpuid (for F16C), which in a virtual machine traps to the hypervisor and costs
// microseconds, and every call of the library asks.
bool cpu_check(Isa isa) noexcept {
    __builtin_cpu_init();
    switch (isa) {
        case Isa::Scalar:
            return true;
#define BATCHTEX_ISA_RUNS(E, ns) \
    case Isa::E:                 \
        return BATCHTEX_CPU_SUPPORTS_##ns;
            BATCHTEX_FOR_EACH_SIMD_ISA(BATCHTEX_ISA_RUNS)
#undef BATCHTEX_ISA_RUNS
        default:
            return false;
    }
}

bool cpu_runs(Isa isa) noexcept {
    static const unsigned runs = [] {
        unsigned m = 0;
        for (Isa i : kAllIsas)
            if (cpu_check(i)) m |= 1u << unsigned(i);
        return m;
    }();
    return (runs >> unsigned(isa)) & 1u;
}

std::string isa_names() {
    std::string names;
    for (Isa i : kAllIsas) names += std::string(names.empty() ? "" : ", ") + isa_name(i);
    return names;
}

}  // namespace

const char* isa_name(Isa isa) noexcept {
    switch (isa) {
        case Isa::Auto:
            return "auto";
        case Isa::Scalar:
            return "scalar";
#define BATCHTEX_ISA_NAME(E, ns) \
    case Isa::E:                 \
        return #ns;
            BATCHTEX_FOR_EACH_SIMD_ISA(BATCHTEX_ISA_NAME)
#undef BATCHTEX_ISA_NAME
    }
    return "?";
}

Isa parse_isa(std::string_view name) {
    for (Isa i : kAllIsas)
        if (name == isa_name(i)) return i;
    throw Error("unknown ISA '" + std::string(name) + "' (expected " + isa_names() + ")");
}

Isa detected_isa() noexcept {
    Isa best = Isa::Scalar;
    // Worst to best; each ISA's check includes everything the lower ones need.
    for (Isa i : kAllIsas)
        if (i != Isa::Auto && cpu_runs(i)) best = i;
    return best;
}

Isa active_isa() noexcept {
    static const Isa active = [] {
        const Isa best = detected_isa();
        const char* env = std::getenv("BATCHTEX_ISA");
        if (!env) return best;
        try {
            const Isa forced = parse_isa(env);
            return forced != Isa::Auto && int(forced) < int(best) && cpu_runs(forced) ? forced
                                                                                      : best;
        } catch (const Error&) {
            return best;
        }
    }();
    return active;
}

std::vector<Isa> supported_isas() {
    std::vector<Isa> v;
    for (Isa i : kAllIsas)
        if (i != Isa::Auto && cpu_runs(i)) v.push_back(i);
    return v;
}

namespace base {

Isa checked_isa(Isa requested, const char* what) {
    const Isa isa = requested == Isa::Auto ? active_isa() : requested;
    if (!cpu_runs(isa))
        throw Error(std::string(what) + "ISA " + isa_name(isa) +
                    " is not supported by this CPU (best: " + isa_name(detected_isa()) + ")");
    return isa;
}

}  // namespace base
}  // namespace batchtex
