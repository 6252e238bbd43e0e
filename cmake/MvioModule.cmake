# Compile options shared by every mvio target.
function(mvio_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wold-style-cast -Woverloaded-virtual)
  if(MVIO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# mvio_add_module(NAME SOURCES ... DEPS ... [PRIVATE_DEPS ...])
# One module = one library target mvio_<name> whose public headers live in
# src/<name>/include/mvio/<name>/. Only the modules listed in DEPS are visible to it, so an
# upward #include (imu including graph, say) fails to compile.
function(mvio_add_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  if(M_SOURCES)
    add_library(mvio_${name} ${M_SOURCES})
    target_include_directories(mvio_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(mvio_${name} PUBLIC ${M_DEPS} PRIVATE ${M_PRIVATE_DEPS})
    mvio_set_warnings(mvio_${name})
  else()
    add_library(mvio_${name} INTERFACE)
    target_include_directories(mvio_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(mvio_${name} INTERFACE ${M_DEPS})
  endif()
  add_library(mvio::${name} ALIAS mvio_${name})
endfunction()
