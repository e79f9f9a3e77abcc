# Every examples/*.cpp is one executable of the same name.
file(GLOB apes_examples CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${apes_examples})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE apes::apes apes_precompiled apes_build_flags)
endforeach()
