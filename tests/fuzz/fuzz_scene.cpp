// Fuzz target: arbitrary bytes as a scene file (JSON) into parse_scene.
// Byte 0 is skipped (it once chose a parse option; the corpus keeps its layout); the rest
// is the text.
#include <cstring>

#include "fuzz_targets.h"
#include "report/scene_file.h"

namespace batchtex::fuzz {

std::string scene_input(const uint8_t* data, size_t size) {
    if (size == 0) return {};
    const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
    const std::string file = "fuzz_scene.json";
    std::string key;
    try {
        key = parse_scene(text, file).key();
    } catch (const Error& e) {
        if (std::strncmp(e.what(), file.c_str(), file.size()) != 0)
            return std::string("Error does not start with the file's name: ") + e.what();
        return {};
    } catch (const std::exception& e) {
        return std::string("parse_scene threw a non-batchtex exception: ") + e.what();
    }
    // A scene that parses parses again to the same scene.
    try {
        if (parse_scene(text, file).key() != key) return "parsing twice gave two scenes";
    } catch (const std::exception& e) {
        return std::string("the second parse threw: ") + e.what();
    }
    return {};
}

}  // namespace batchtex::fuzz
