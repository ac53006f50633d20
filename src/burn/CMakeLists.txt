# simffd_burn — the built-in burning simulation (CPU, deterministic): a user of
# simffd::core, not part of the library.
add_library(simffd_burn STATIC burn.cpp burn.hpp burn_detail.hpp ignition.cpp plume.cpp)
target_include_directories(simffd_burn PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(simffd_burn PUBLIC simffd::core)
target_compile_features(simffd_burn PUBLIC cxx_std_20)
target_compile_options(simffd_burn PRIVATE -Wall -Wextra)
