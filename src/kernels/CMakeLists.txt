# The choice of table is baseline code; every *_isa.cpp is compiled once per ISA (each
# includes its *-inl.h templates).
target_sources(batchtex_core PRIVATE kernels.cpp texture_args.cpp)
foreach(isa IN LISTS BATCHTEX_BUILT_ISAS)
  target_sources(batchtex_kernels_${isa} PRIVATE kernels_isa.cpp kernels_half_isa.cpp
                 kernels_uint16_isa.cpp kernels_uint8_isa.cpp lean_isa.cpp env_isa.cpp)
endforeach()
