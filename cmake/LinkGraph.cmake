# Which libraries each of the project's libraries links, directly or through others, written
# at configure time for the check in cmake/CheckRuntimeLinks.cmake (ctest
# build.runtime_links_no_offline): the runtime stages must not pull in training, corpora or
# benchmark code, so the server links only what it runs.

# The stage libraries the server and the live CLI commands run.
set(DANCECRAFT_RUNTIME_LIBRARIES core motion audio analysis inbetween synth server preview)
# Offline: training, corpus readers, benchmark protocols. Only the CLI's train and bench
# commands, the benches and the tests link these.
set(DANCECRAFT_OFFLINE_LIBRARIES analysis_train inbetween_train)

# Every target `target` reaches through link dependencies (private ones of a static library
# included: they end up in whatever links it), into `out_var`.
function(dancecraft_link_closure target out_var)
  set(seen)
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    if(NOT TARGET ${t})
      continue()
    endif()
    get_target_property(aliased ${t} ALIASED_TARGET)
    if(aliased)
      set(t ${aliased})
    endif()
    if(t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(type ${t} TYPE)
    set(deps)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND deps ${direct})
      endif()
    endif()
    get_target_property(iface ${t} INTERFACE_LINK_LIBRARIES)
    if(iface)
      list(APPEND deps ${iface})
    endif()
    foreach(d IN LISTS deps)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" d "${d}")
      if(TARGET ${d})
        list(APPEND todo ${d})
      endif()
    endforeach()
  endwhile()
  list(REMOVE_ITEM seen ${target})
  set(${out_var} ${seen} PARENT_SCOPE)
endfunction()

# One line per project library: "name: dep dep ...", with the stage names (dancecraft_ dropped).
function(dancecraft_write_link_graph file)
  set(text "")
  foreach(lib IN LISTS DANCECRAFT_RUNTIME_LIBRARIES DANCECRAFT_OFFLINE_LIBRARIES)
    dancecraft_link_closure(dancecraft_${lib} closure)
    set(names)
    foreach(c IN LISTS closure)
      if(c MATCHES "^dancecraft_(.*)$")
        list(APPEND names ${CMAKE_MATCH_1})
      endif()
    endforeach()
    list(JOIN names " " joined)
    string(APPEND text "${lib}: ${joined}\n")
  endforeach()
  file(WRITE ${file} "${text}")
endfunction()
