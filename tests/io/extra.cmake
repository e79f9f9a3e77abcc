# io/ reads and writes JSON with nlohmann-json. Once apes::apes itself links
# nlohmann_json::nlohmann_json (it must, since io/ and nn/serialize.hpp are public headers), this is
# redundant but harmless.
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(apes_test_${layer} PRIVATE nlohmann_json::nlohmann_json)
