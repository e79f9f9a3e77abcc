# Included by the installed package config (apesConfig.cmake) and by apes added to another project
# (add_subdirectory, FetchContent). apes is header-only: its code is compiled in the consumer's
# targets, with the consumer's flags. A consumer on a single-config generator (Makefiles, Ninja)
# that sets no build type compiles it without optimisation (-O0), and training is then tens of
# times slower (66 times in the measurement of issue 32). A warning, not a Release default: the
# build type is the consumer's setting for all of its targets (a package that changed it would
# change how the consumer's own code is compiled and debugged, behind its back), and an empty
# build type with optimisation in CMAKE_CXX_FLAGS is a choice, which gets no warning.
get_property(_apes_multi_config GLOBAL PROPERTY GENERATOR_IS_MULTI_CONFIG)
if(NOT _apes_multi_config AND NOT CMAKE_BUILD_TYPE
   AND NOT CMAKE_CXX_FLAGS MATCHES "(^| )-O[1-3sz]|-Ofast")
  message(WARNING
    "apes: CMAKE_BUILD_TYPE is empty, so this project compiles apes (header-only) at -O0, without "
    "optimisation: training runs tens of times slower. Configure with -DCMAKE_BUILD_TYPE=Release "
    "(or RelWithDebInfo).")
endif()
unset(_apes_multi_config)
