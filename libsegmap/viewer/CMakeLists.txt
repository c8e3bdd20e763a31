# The browser viewer's page (docs/viewer.md): index.html.in with three.js r111 and its OrbitControls
# (Debian's libjs-three, MIT licence) and the viewer's own viewer.js and viewer.css inlined into one file,
# <build>/share/segmap/viewer/index.html. segmap-localize copies it into <out>/viewer/ beside the run's data
# (it looks for it at <its bin/>/../share/segmap/viewer/index.html: the build tree and the installed tree).
# No npm and no network: without libjs-three the page is not built and segmap-localize says so.
find_file(SEGMAP_THREE_JS three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH
          DOC "three.js r111 (Debian's libjs-three) for the viewer page")
find_file(SEGMAP_THREE_ORBIT_JS OrbitControls.js PATHS /usr/share/javascript/three/examples/js/controls NO_DEFAULT_PATH
          DOC "three.js OrbitControls (Debian's libjs-three) for the viewer page")
if(SEGMAP_THREE_JS AND SEGMAP_THREE_ORBIT_JS)
  set(_page ${CMAKE_BINARY_DIR}/share/segmap/viewer/index.html)
  set(_src ${CMAKE_CURRENT_SOURCE_DIR})
  add_custom_command(OUTPUT ${_page}
    COMMAND ${CMAKE_COMMAND} -DTEMPLATE=${_src}/index.html.in -DTHREE_JS=${SEGMAP_THREE_JS}
            -DORBIT_JS=${SEGMAP_THREE_ORBIT_JS} -DVIEWER_JS=${_src}/viewer.js -DVIEWER_CSS=${_src}/viewer.css
            -DOUT=${_page} -P ${_src}/inline_page.cmake
    DEPENDS ${_src}/index.html.in ${_src}/viewer.js ${_src}/viewer.css ${_src}/inline_page.cmake
            ${SEGMAP_THREE_JS} ${SEGMAP_THREE_ORBIT_JS}
    COMMENT "Viewer page: three.js and viewer.js inlined into share/segmap/viewer/index.html"
    VERBATIM)
  add_custom_target(segmap_viewer_page ALL DEPENDS ${_page})
  set_property(GLOBAL PROPERTY SEGMAP_VIEWER_PAGE ${_page})
  install(FILES ${_page} DESTINATION ${CMAKE_INSTALL_DATADIR}/segmap/viewer)
  message(STATUS "Viewer page: three.js from ${SEGMAP_THREE_JS}")
else()
  message(WARNING "three.js not found (/usr/share/javascript/three/three.min.js and examples/js/controls/"
                  "OrbitControls.js, Debian's libjs-three): the viewer page is not built and segmap-localize writes "
                  "no viewer/ (scripts/install-deps.sh installs libjs-three; then re-run cmake)")
endif()
