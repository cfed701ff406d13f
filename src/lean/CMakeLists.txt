target_sources(batchtex_core PRIVATE lean_map.cpp leadr_map.cpp leadr_env.cpp)
