// The version of apes. CMakeLists.txt reads it from here: this is the one place to change it.
#pragma once

#define APES_VERSION_MAJOR 0
#define APES_VERSION_MINOR 1
#define APES_VERSION_PATCH 0
#define APES_VERSION_STRING "0.1.0"
