// batchtex: the whole public API.
#pragma once

#include "batchtex/direction.h"
#include "batchtex/env_convert.h"
#include "batchtex/env_layouts.h"
#include "batchtex/env_sampling.h"
#include "batchtex/envmap.h"
#include "batchtex/footprint.h"
#include "batchtex/hdr_merge.h"
#include "batchtex/image.h"
#include "batchtex/leadr.h"
#include "batchtex/lean.h"
#include "batchtex/requests.h"
#include "batchtex/sampler.h"
#include "batchtex/texture_set.h"
#include "batchtex/tile_cache.h"
#include "batchtex/types.h"
#include "batchtex/version.h"
