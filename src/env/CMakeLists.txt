target_sources(batchtex_core PRIVATE
  envmap.cpp
  env_io.cpp
  env_convert.cpp
  env_distribution.cpp
  builtin_sky.cpp
  channel_file.cpp
)
