// Declared lengths in PNG and OpenEXR headers against the file's size. Found by the image
// fuzz target (tests/fuzz): a 362-byte PNG whose tEXt chunk claims 1.7 GB made libpng,
// inside OIIO's open(), allocate 1.8 GB and take 15 s; an EXR attribute of an unknown type
// claiming gigabytes does the same in OpenEXR's OpaqueAttribute.
#include "image/file_check.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>

#include "batchtex/types.h"

namespace batchtex::detail {

namespace {

[[noreturn]] void fail(const std::string& filename, const std::string& why) {
    throw Error("cannot load '" + filename + "': " + why);
}

class File {
  public:
    explicit File(const std::string& name) : f_(std::fopen(name.c_str(), "rb"), &std::fclose) {
        if (f_ && std::fseek(f_.get(), 0, SEEK_END) == 0) size_ = std::ftell(f_.get());
    }
    bool ok() const { return f_ && size_ > 0; }
    long size() const { return size_; }
    bool read(long at, void* buf, size_t n) {
        return std::fseek(f_.get(), at, SEEK_SET) == 0 && std::fread(buf, 1, n, f_.get()) == n;
    }

  private:
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f_;
    long size_ = 0;
};

void check_png(File& f, const std::string& filename) {
    long pos = 8;
    while (pos + 8 <= f.size()) {
        unsigned char h[8];
        if (!f.read(pos, h, 8)) return;
        const uint32_t len =
            uint32_t(h[0]) << 24 | uint32_t(h[1]) << 16 | uint32_t(h[2]) << 8 | h[3];
        const std::string type(reinterpret_cast<const char*>(h + 4), 4);
        if (double(pos) + 12.0 + len > double(f.size()))
            fail(filename, "corrupt PNG: chunk '" + type + "' at byte " + std::to_string(pos) +
                               " declares " + std::to_string(len) +
                               " bytes, past the end of the file (" + std::to_string(f.size()) +
                               " bytes)");
        if (type == "IEND") return;
        pos += 12 + long(len);
    }
}

// Reads a NUL-terminated name of at most 255 bytes at pos; false at the end of the file.
bool read_name(File& f, long& pos, std::string& name) {
    name.clear();
    for (int i = 0; i < 256; ++i) {
        char c;
        if (!f.read(pos++, &c, 1)) return false;
        if (c == 0) return true;
        name.push_back(c);
    }
    return false;  // too long: OpenEXR rejects it itself
}

void check_exr(File& f, const std::string& filename) {
    unsigned char version[4];
    if (!f.read(4, version, 4)) return;
    const bool multipart = version[1] & 0x10;
    long pos = 8;
    // One header (single part) or a list of headers ended by an empty one (multipart);
    // each is attributes (name, type, int32 size, value) ended by an empty name.
    for (int part = 0; part < 1 << 16; ++part) {
        std::string name, type;
        int attributes = 0;
        for (;; ++attributes) {
            if (!read_name(f, pos, name)) return;
            if (name.empty()) break;
            if (!read_name(f, pos, type)) return;
            unsigned char b[4];
            if (!f.read(pos, b, 4)) return;
            const int32_t size = int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 |
                                         uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
            pos += 4;
            if (size < 0 || double(pos) + size > double(f.size()))
                fail(filename, "corrupt OpenEXR header: attribute '" + name + "' (" + type +
                                   ") declares " + std::to_string(size) +
                                   " bytes, past the end of the file (" + std::to_string(f.size()) +
                                   " bytes)");
            pos += size;
        }
        if (!multipart || attributes == 0) return;
    }
}

}  // namespace

void check_file_headers(const std::string& filename) {
    File f(filename);
    if (!f.ok()) return;
    unsigned char magic[8];
    if (!f.read(0, magic, 8)) return;
    if (std::memcmp(magic, "\x89PNG\r\n\x1a\n", 8) == 0) check_png(f, filename);
    if (std::memcmp(magic, "\x76\x2f\x31\x01", 4) == 0) check_exr(f, filename);
}

}  // namespace batchtex::detail
