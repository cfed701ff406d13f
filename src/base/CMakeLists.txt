target_sources(batchtex_core PRIVATE isa.cpp)
