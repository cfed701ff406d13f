// batchtex: the whole public API.
#pragma once

#include "batchtex/direction.h"
#include "batchtex/env_convert.h"
#include "batchtex/env_layouts.h"
#include "batchtex/envmap.h"
#include "batchtex/footprint.h"
#include "batchtex/hdr_merge.h"
#include "batchtex/image.h"
#include "batchtex/metrics.h"
#include "batchtex/requests.h"
#include "batchtex/sampler.h"
#include "batchtex/scene.h"
#include "batchtex/scene_file.h"
#include "batchtex/scene_run.h"
#include "batchtex/truth.h"
#include "batchtex/types.h"
#include "batchtex/version.h"
