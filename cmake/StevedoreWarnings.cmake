# One place for compiler warnings, applied per target (never globally).
function(stevedore_set_warnings target)
  target_compile_options(${target} PRIVATE
    $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor
      -Wcast-align -Wunused -Woverloaded-virtual -Wnull-dereference
      -Wformat=2 -Wimplicit-fallthrough>)
endfunction()
