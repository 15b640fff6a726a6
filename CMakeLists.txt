cmake_minimum_required(VERSION 3.25)
project(motionstyle VERSION 0.1.0 LANGUAGES CXX)

# Release unless the caller says otherwise: speed is part of correctness here.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(MOTIONSTYLE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MOTIONSTYLE_NATIVE "Optimise for this machine's CPU (-march=native); turn off for portable binaries" ON)
option(MOTIONSTYLE_BUILD_TESTS "Build the unit tests" ON)
option(MOTIONSTYLE_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(MOTIONSTYLE_TSAN "Build with ThreadSanitizer (not with MOTIONSTYLE_SANITIZE)" OFF)
option(MOTIONSTYLE_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

add_compile_options(-Wall -Wextra)
# GCC 12 reports -Wmaybe-uninitialized inside its own AVX-512 intrinsics headers when Eigen
# inlines them (GCC bug 105593); it says nothing about our code, so it is off for GCC < 13.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-maybe-uninitialized)
endif()
if(MOTIONSTYLE_NATIVE)
  add_compile_options(-march=native)
endif()
if(MOTIONSTYLE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MOTIONSTYLE_FUZZ)
  # Everything instrumented for coverage and ASan/UBSan, so the fuzz targets see into the
  # engine and the server; each target links libFuzzer itself.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MOTIONSTYLE_TSAN)
  if(MOTIONSTYLE_SANITIZE)
    message(FATAL_ERROR "MOTIONSTYLE_TSAN and MOTIONSTYLE_SANITIZE exclude each other: one build each")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# tcmalloc (gperftools' tcmalloc_minimal) under the long-running programs, the server and the
# client: a stream's messages allocate and free on gRPC's threads, where glibc's malloc cost a
# sixth of the server's throughput (bench/RESULTS.md, "Capacity"). Off under the sanitizers,
# which bring their own allocator; MOTIONSTYLE_ALLOCATOR is empty then.
option(MOTIONSTYLE_TCMALLOC "Link motionstyle-server and motionstyle-client with tcmalloc_minimal" ON)
set(MOTIONSTYLE_ALLOCATOR "")
if(MOTIONSTYLE_TCMALLOC AND NOT (MOTIONSTYLE_SANITIZE OR MOTIONSTYLE_TSAN OR MOTIONSTYLE_FUZZ))
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(TCMALLOC REQUIRED IMPORTED_TARGET libtcmalloc_minimal)
  # Linked even though no symbol is named: it replaces malloc by being there.
  set(MOTIONSTYLE_ALLOCATOR -Wl,--no-as-needed PkgConfig::TCMALLOC -Wl,--as-needed)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# SLEEF: the standard vectorised elementary functions (PyTorch's and Arm's libraries use it);
# the engine takes the atan2 of Euler angles and exp maps two to a vector call (rotation.cc).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef)
find_package(OpenMP REQUIRED)
find_package(absl REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)

# Where the bundled default model lives; programs fall back to it when --model is absent.
set(MOTIONSTYLE_DEFAULT_MODEL "${CMAKE_CURRENT_SOURCE_DIR}/models/default.safetensors"
    CACHE FILEPATH "Model loaded when no --model is given")
# The neutral walk streams whiten with when no source statistics are registered.
set(MOTIONSTYLE_DEFAULT_NEUTRAL_PRIOR "${CMAKE_CURRENT_SOURCE_DIR}/examples/dataset-2_walk_normal_001.bvh"
    CACHE FILEPATH "Neutral prior of the server's streams when no --neutral-prior is given")

add_subdirectory(engine)

# The service: protocol, server and client, thin layers over the engine.
option(MOTIONSTYLE_BUILD_SERVICE "Build the gRPC server and client" ON)
if(MOTIONSTYLE_BUILD_SERVICE)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  find_package(prometheus-cpp CONFIG REQUIRED)
  find_package(spdlog REQUIRED)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(client)
endif()

if(MOTIONSTYLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The Python client (after the tests: its own test is a ctest one).
if(MOTIONSTYLE_BUILD_SERVICE)
  add_subdirectory(python)
endif()
if(MOTIONSTYLE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
