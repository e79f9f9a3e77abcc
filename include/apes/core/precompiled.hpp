// APES_PRECOMPILED_FUNCTION: how a non-template function that this project's build compiles once
// is declared and defined.
//
// Such a function is declared in its header and defined in a companion `-inl.hpp` (the split
// spdlog uses for its compiled mode). In a project that includes the headers only, the header
// includes the `-inl.hpp` and the function is inline. In this project's own build
// (APES_PRECOMPILED_TRAINERS, the build's one switch for code compiled once: see
// apes/paper/corridor.hpp) every unit sees the declaration alone, and the build's apes_precompiled
// library compiles the definition once (precompiled/io.cpp includes the `-inl.hpp`).
#pragma once

#ifdef APES_PRECOMPILED_TRAINERS
#define APES_PRECOMPILED_FUNCTION
#else
#define APES_PRECOMPILED_FUNCTION inline
#endif
