find_package(GTest REQUIRED)
include(GoogleTest)

# One test program; each test_*.cpp mirrors a source file or a behaviour of MODEL.md §6.
file(GLOB VCLAY_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(vclay_tests ${VCLAY_TEST_SOURCES} support.cpp alloc_count.cpp reference/test_reference_engine.cpp)
if(VCLAY_SANITIZE)  # includes OpenVDB: see the top-level CMakeLists.txt
  set_source_files_properties(test_document.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=alignment)
endif()
target_include_directories(vclay_tests PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vclay_tests PRIVATE vclay_io vclay_export vclay_reference GTest::gtest_main nlohmann_json::nlohmann_json OpenVDB::openvdb)
target_compile_definitions(vclay_tests PRIVATE
  VCLAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VCLAY_BINARY="$<TARGET_FILE:vclay>")
add_dependencies(vclay_tests vclay)
# Two processes: the scene runs are cached within a process, so their tests share one run.
add_test(NAME behaviour COMMAND vclay_tests --gtest_filter=Scenes*:Behaviour*)
add_test(NAME units COMMAND vclay_tests --gtest_filter=-Scenes*:Behaviour*:AppGui*)
# The sculpting window driven by xdotool under xvfb-run (tests/test_app_gui.cpp).
add_test(NAME gui COMMAND vclay_tests --gtest_filter=AppGui*)
set_tests_properties(behaviour units gui PROPERTIES TIMEOUT 1200)
