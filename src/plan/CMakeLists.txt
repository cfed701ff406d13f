# The planner and the public footprint functions decide as the reference does: built with it.
target_sources(batchtex_reference PRIVATE footprint.cpp planner.cpp)
