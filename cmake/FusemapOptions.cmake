# Compiler options applied to fusemap's own targets only (dependencies keep their own flags).
function(fusemap_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wcast-align -Wunused -Woverloaded-virtual -Werror)
  if(FUSEMAP_SANITIZE)
    # UB aborts (GCC would only print and go on), so that a finding fails its test.
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined
                                             -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(FUSEMAP_FUZZ)
    # Coverage for libFuzzer plus ASan/UBSan; UB aborts so that the fuzzer keeps the input. -O1
    # follows the build type's flags and wins over them.
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                             -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
  if(FUSEMAP_NATIVE)
    # Debian's Ceres is built for 16-byte alignment; AVX code must agree with it or free() crashes.
    target_compile_options(${target} PRIVATE -march=native)
    target_compile_definitions(${target} PRIVATE EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endfunction()

# fusemap_library(NAME SOURCES ... DEPS ...): one library target per layer, `fusemap::NAME`.
function(fusemap_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(fusemap_${name} ${ARG_SOURCES})
  add_library(fusemap::${name} ALIAS fusemap_${name})
  target_include_directories(fusemap_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(fusemap_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  fusemap_target_options(fusemap_${name})
endfunction()

# fusemap_first_missing(OUT DEP...): the first DEP that is not a target (empty when all are), so
# tests and benchmarks of layers left out with -DFUSEMAP_LAYERS are skipped with a message.
function(fusemap_first_missing out)
  foreach(dep ${ARGN})
    if(NOT TARGET ${dep})
      set(${out} ${dep} PARENT_SCOPE)
      return()
    endif()
  endforeach()
  set(${out} "" PARENT_SCOPE)
endfunction()
