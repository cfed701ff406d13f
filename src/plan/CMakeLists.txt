# The planner and the public footprint functions decide as the reference does: built with it.
target_sources(batchtex_reference PRIVATE footprint.cpp planner.cpp)
# The batch order only orders requests (it decides no result).
target_sources(batchtex_core PRIVATE batch_order.cpp)
