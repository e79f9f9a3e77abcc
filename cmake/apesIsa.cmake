# The instruction set that apes code is compiled for, one rule for this project's own build
# (CMakeLists.txt) and for the installed package (apesConfig.cmake). The instruction set is part of
# the numerics: the default x86-64-v3 (AVX2, FMA, BMI2: Intel Core since Haswell, AMD since
# Excavator) gives the same bits for the same seed on every such CPU, APES_NATIVE the fastest code
# for this CPU only (docs/reproduce.md, "Same seed, another CPU"). Other architectures get the
# compiler's default.
function(apes_isa_flags_for out native)
  if(native)
    set(flags -march=native)
  elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    set(flags -march=x86-64-v3)
  else()
    set(flags "")
  endif()
  set(${out} "${flags}" PARENT_SCOPE)
endfunction()
