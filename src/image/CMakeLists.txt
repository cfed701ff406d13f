target_sources(batchtex_core PRIVATE
  color.cpp
  io.cpp
  file_check.cpp
  request_file.cpp
  hdr_merge.cpp
  response_curve.cpp
  hdr_synthetic.cpp
  pyramid.cpp
  texture_set.cpp
  file_info.cpp
  tile_cache.cpp
  tiff_tiles.cpp
)
