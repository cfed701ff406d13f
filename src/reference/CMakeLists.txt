target_sources(batchtex_reference PRIVATE
  texel.cpp
  point.cpp
  bilinear.cpp
  bicubic.cpp
  trilinear.cpp
  aniso.cpp
  ewa.cpp
  lean.cpp
  leadr.cpp
  stochastic.cpp
  env_sample.cpp
)
