# src/plant: the vehicle's physics and its sensors (docs/plant.md). Depends on nothing
# else of ours: Bullet, Eigen, yaml-cpp (world files), fmt.
file(GLOB agv_plant_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(agv_plant STATIC ${agv_plant_sources})
add_library(agv::plant ALIAS agv_plant)
target_include_directories(agv_plant PUBLIC ${PROJECT_SOURCE_DIR}/src)
# Bullet: CMake's FindBullet module gives absolute include dirs and libraries.
target_include_directories(agv_plant SYSTEM PUBLIC ${BULLET_INCLUDE_DIRS})
target_compile_definitions(agv_plant PUBLIC ${BULLET_DEFINITIONS})
target_link_libraries(agv_plant PUBLIC Eigen3::Eigen ${BULLET_LIBRARIES} yaml-cpp agv::yaml_input fmt::fmt
                      PRIVATE agv_warnings)

# benchmarks/plant: the plant's real-time factor (benchmarks/run plant).
add_executable(plant_bench ${PROJECT_SOURCE_DIR}/benchmarks/plant/plant_bench.cpp)
target_link_libraries(plant_bench PRIVATE agv_plant CLI11::CLI11 agv_warnings)
target_include_directories(plant_bench PRIVATE ${PROJECT_SOURCE_DIR}/benchmarks)
target_compile_definitions(plant_bench PRIVATE AGV_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/fixtures")
