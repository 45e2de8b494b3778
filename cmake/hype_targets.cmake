# Settings for hype's own targets (tests, examples, benchmarks): warnings and sanitizers.
# They are PRIVATE to those targets and never leak to consumers of hype::hype.
# Supported compilers: GCC and Clang (C++20). MSVC is not supported: the library uses unsigned __int128
# (core/rng.hpp) and GNU attributes.

function(hype_target_defaults target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
    if(HYPE_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
    if(HYPE_SANITIZE)
      target_compile_options(${target} PRIVATE -fsanitize=${HYPE_SANITIZE} -fno-omit-frame-pointer
                                               -fno-sanitize-recover=all)
      target_link_options(${target} PRIVATE -fsanitize=${HYPE_SANITIZE})
    endif()
  endif()
endfunction()
