// batchtex: the whole public API.
#pragma once

#include "batchtex/direction.h"
#include "batchtex/envmap.h"
#include "batchtex/footprint.h"
#include "batchtex/image.h"
#include "batchtex/lean.h"
#include "batchtex/lean_scene.h"
#include "batchtex/metrics.h"
#include "batchtex/requests.h"
#include "batchtex/sampler.h"
#include "batchtex/scene.h"
#include "batchtex/truth.h"
#include "batchtex/types.h"
#include "batchtex/version.h"
