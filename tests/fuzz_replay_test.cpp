// The fuzz targets' checked-in seed corpora and regression inputs (tests/fuzz/corpus/NAME,
// tests/fuzz/regressions/NAME) through their entry functions, in every build of the suite
// (g++ Release, ASan + UBSan, every BATCHTEX_ISA): a fixed crasher stays fixed.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "doctest_strings.h"
#include "fuzz/fuzz_targets.h"

namespace fs = std::filesystem;

namespace {

using Entry = std::string (*)(const uint8_t*, size_t);

// Replays every file of the target's corpus and regressions; returns how many ran.
size_t replay(const std::string& name, Entry entry) {
    size_t count = 0;
    for (const char* kind : {"corpus", "regressions"}) {
        const fs::path dir = fs::path(BATCHTEX_FUZZ_DIR) / kind / name;
        if (!fs::is_directory(dir)) continue;
        std::vector<fs::path> files;
        for (const auto& e : fs::directory_iterator(dir))
            if (e.is_regular_file()) files.push_back(e.path());
        std::sort(files.begin(), files.end());
        for (const fs::path& p : files) {
            std::ifstream f(p, std::ios::binary);
            const std::vector<char> bytes((std::istreambuf_iterator<char>(f)),
                                          std::istreambuf_iterator<char>());
            const std::string bad =
                entry(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
            CHECK_MESSAGE(bad.empty(), p.string() << ": " << bad);
            ++count;
        }
    }
    return count;
}

}  // namespace

TEST_CASE("fuzz: the sample target's corpus and regressions replay cleanly") {
    CHECK(replay("sample", &batchtex::fuzz::sample_input) >= 4);
}

TEST_CASE("fuzz: the image target's corpus and regressions replay cleanly") {
    CHECK(replay("image", &batchtex::fuzz::image_input) >= 4);
}

TEST_CASE("fuzz: the scene target's corpus and regressions replay cleanly") {
    CHECK(replay("scene", &batchtex::fuzz::scene_input) >= 4);
}

TEST_CASE("fuzz: the env target's corpus and regressions replay cleanly") {
    CHECK(replay("env", &batchtex::fuzz::env_input) >= 4);
}
