// Layer data/: whole-episode storage, the episode replay and batch assembly of tiled histories.
#pragma once
#include "apes/data/batch.hpp"
#include "apes/data/episode.hpp"
#include "apes/data/replay.hpp"
