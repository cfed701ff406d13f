// The texture filters of one ISA for uint16 texels (converted in registers, kernels/texel-inl.h):
// the filters of kernels_isa.cpp compiled once more for this format, in a TU of their own.
#define BATCHTEX_TEXEL_FORMAT UInt16
#include "kernels/kernels.h"
#include "kernels/texture_table-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {

constexpr KernelTable texture_kernels_uint16 = texture_table(nullptr);

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
