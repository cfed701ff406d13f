target_sources(batchtex_core PRIVATE lean_map.cpp)
