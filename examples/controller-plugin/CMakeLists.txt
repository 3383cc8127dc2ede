# An out-of-tree control law for qcar: builds against the installed SDK.
#   cmake -S examples/controller-plugin -B build-plugin -DCMAKE_PREFIX_PATH=/opt/qcar
#   cmake --build build-plugin
#   qcar simulate --controller plugin:$PWD/build-plugin/qcar_law_hook.so
cmake_minimum_required(VERSION 3.25)
project(qcar_law_hook LANGUAGES CXX)

find_package(qcar 0.1 REQUIRED COMPONENTS sdk)

# A MODULE library (dlopen'ed, never linked); no "lib" prefix.
add_library(qcar_law_hook MODULE hook_law.cpp)
target_link_libraries(qcar_law_hook PRIVATE qcar::sdk)
set_target_properties(qcar_law_hook PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden)
