# nn/serialize.hpp stores parameters with nlohmann-json (CBOR). Once apes::apes itself links
# nlohmann_json::nlohmann_json (it must, since the header is public), this is redundant but harmless.
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(apes_test_${layer} PRIVATE nlohmann_json::nlohmann_json)
