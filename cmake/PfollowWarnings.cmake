# pfollow_project_warnings(<target>): warnings as errors on pfollow's own targets only.
# Never attached to pfollow::pfollow / pfollow::opencv, so consumers are not affected.
function(pfollow_project_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE
      -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Werror)
  elseif(MSVC)
    target_compile_options(${target} PRIVATE /W4 /WX)
  endif()
endfunction()
