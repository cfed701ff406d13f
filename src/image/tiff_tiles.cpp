// TIFF tile positions from the file's directories, and a whole-stream deflate check.
#include "image/tiff_tiles.h"

#include <algorithm>
#include <cstring>
#include <unistd.h>
#include <zlib.h>

namespace batchtex::detail {

namespace {

constexpr int kMaxDirectories = 64;

class Reader {
  public:
    Reader(int fd, bool little) : fd_(fd), little_(little) {}
    bool bytes(uint64_t at, void* out, size_t n) const {
        return ::pread(fd_, out, n, off_t(at)) == ssize_t(n);
    }
    uint64_t value(const uint8_t* p, int size) const {
        uint64_t v = 0;
        for (int i = 0; i < size; ++i) v |= uint64_t(p[little_ ? i : size - 1 - i]) << (8 * i);
        return v;
    }
    bool u(uint64_t at, int size, uint64_t& v) const {
        uint8_t b[8];
        if (!bytes(at, b, size_t(size))) return false;
        v = value(b, size);
        return true;
    }

  private:
    int fd_;
    bool little_;
};

int type_size(uint64_t type) {
    switch (type) {
        case 3:
            return 2;  // SHORT
        case 4:
            return 4;  // LONG
        case 16:
            return 8;  // LONG8 (BigTIFF)
        default:
            return 0;
    }
}

}  // namespace

bool read_tiff_tile_index(int fd, TiffTileIndex& index, std::string& why) {
    uint8_t head[16];
    if (::pread(fd, head, 16, 0) < 8) return why = "too short for a TIFF header", false;
    const bool little = head[0] == 'I' && head[1] == 'I';
    if (!little && !(head[0] == 'M' && head[1] == 'M')) return why = "not a TIFF", false;
    const Reader r(fd, little);
    const uint64_t magic = r.value(head + 2, 2);
    const bool big = magic == 43;
    if (magic != 42 && !big) return why = "not a TIFF", false;
    const int off_size = big ? 8 : 4, count_size = big ? 8 : 2, entry_size = big ? 20 : 12;
    uint64_t ifd = big ? r.value(head + 8, 8) : r.value(head + 4, 4);
    index.directories.clear();
    index.little_endian = little;
    while (ifd != 0) {
        if (index.directories.size() == size_t(kMaxDirectories))
            return why = "more than " + std::to_string(kMaxDirectories) + " directories", false;
        uint64_t n = 0;
        if (!r.u(ifd, count_size, n) || n > 4096) return why = "unreadable directory", false;
        std::vector<uint8_t> entries(size_t(n) * size_t(entry_size));
        if (!r.bytes(ifd + uint64_t(count_size), entries.data(), entries.size()))
            return why = "unreadable directory", false;
        TiffTileIndex::Directory d;
        int planar = 1;
        for (uint64_t k = 0; k < n; ++k) {
            const uint8_t* e = entries.data() + k * uint64_t(entry_size);
            const uint64_t tag = r.value(e, 2), type = r.value(e + 2, 2);
            const uint64_t count = r.value(e + 4, big ? 8 : 4);
            const uint8_t* field = e + (big ? 12 : 8);
            const int ts = type_size(type);
            if (ts == 0) continue;
            auto values = [&](std::vector<uint64_t>& out) {
                if (count > (uint64_t(1) << 26)) return false;
                out.resize(size_t(count));
                const uint64_t bytes = count * uint64_t(ts);
                std::vector<uint8_t> raw(static_cast<size_t>(bytes));
                if (bytes <= uint64_t(off_size))
                    std::memcpy(raw.data(), field, size_t(bytes));
                else if (!r.bytes(r.value(field, off_size), raw.data(), raw.size()))
                    return false;
                for (size_t i = 0; i < out.size(); ++i)
                    out[i] = r.value(raw.data() + i * size_t(ts), ts);
                return true;
            };
            const uint64_t scalar = r.value(field, ts);
            switch (tag) {
                case 256:
                    d.width = int(scalar);
                    break;
                case 257:
                    d.height = int(scalar);
                    break;
                case 258: {
                    // One value a sample: every sample's, or 0 when they differ.
                    std::vector<uint64_t> bits;
                    if (!values(bits) || bits.empty())
                        return why = "unreadable bits per sample", false;
                    d.bits_per_sample = int(bits[0]);
                    for (uint64_t b : bits)
                        if (b != bits[0]) d.bits_per_sample = 0;
                    break;
                }
                case 259:
                    d.compression = int(scalar);
                    break;
                case 262:
                    d.photometric = int(scalar);
                    break;
                case 277:
                    d.samples_per_pixel = int(scalar);
                    break;
                case 317:
                    d.predictor = int(scalar);
                    break;
                case 339: {
                    std::vector<uint64_t> formats;
                    if (!values(formats) || formats.empty())
                        return why = "unreadable sample format", false;
                    d.sample_format = int(formats[0]);
                    for (uint64_t f : formats)
                        if (f != formats[0]) d.sample_format = 0;
                    break;
                }
                case 284:
                    planar = int(scalar);
                    break;
                case 322:
                    d.tile_width = int(scalar);
                    break;
                case 323:
                    d.tile_height = int(scalar);
                    break;
                case 324:
                    if (!values(d.offsets)) return why = "unreadable tile offsets", false;
                    break;
                case 325:
                    if (!values(d.counts)) return why = "unreadable tile byte counts", false;
                    break;
                default:
                    break;
            }
        }
        if (d.tile_width < 1 || d.tile_height < 1 || planar != 1 || d.offsets.empty() ||
            d.offsets.size() != d.counts.size())
            return why = "a directory is not tiled with interleaved channels", false;
        index.directories.push_back(std::move(d));
        uint64_t next = 0;
        if (!r.u(ifd + uint64_t(count_size) + n * uint64_t(entry_size), off_size, next))
            return why = "unreadable directory link", false;
        ifd = next;
    }
    return true;
}

std::string check_deflate_tile(int fd, const TiffTileIndex::Directory& d, size_t tile) {
    if (tile >= d.offsets.size()) return "tile " + std::to_string(tile) + " is not in the file";
    thread_local std::vector<uint8_t> in, out;
    in.resize(size_t(d.counts[tile]));
    out.resize(64 * 1024);
    if (::pread(fd, in.data(), in.size(), off_t(d.offsets[tile])) != ssize_t(in.size()))
        return "tile data past the end of the file";
    z_stream z{};
    if (inflateInit(&z) != Z_OK) return "zlib: cannot start inflating";
    z.next_in = in.data();
    z.avail_in = uInt(in.size());
    int rc = Z_OK;
    while (rc == Z_OK) {
        z.next_out = out.data();
        z.avail_out = uInt(out.size());
        rc = inflate(&z, Z_NO_FLUSH);
        if (rc == Z_BUF_ERROR && z.avail_in == 0) break;  // input ended before the stream
    }
    const std::string msg = z.msg ? z.msg : "";
    inflateEnd(&z);
    if (rc == Z_STREAM_END) return {};
    if (rc == Z_BUF_ERROR || rc == Z_OK) return "the tile's deflate data ends early";
    return "the tile's deflate data is damaged (zlib: " + (msg.empty() ? std::to_string(rc) : msg) +
           ")";
}

bool tile_sum_rebuildable(const TiffTileIndex& index, const TiffTileIndex::Directory& d) {
    const uint16_t one = 1;
    uint8_t first = 0;
    std::memcpy(&first, &one, 1);
    const bool host_little = first == 1;
    const int bits = d.bits_per_sample;
    if (!index.little_endian || !host_little || !d.deflate() || d.samples_per_pixel < 1 ||
        d.tile_width < 1 || d.tile_height < 1)
        return false;
    if (bits != 8 && bits != 16 && bits != 32) return false;
    if (d.predictor == 1 || d.predictor == 2) return d.sample_format >= 1 && d.sample_format <= 3;
    return d.predictor == 3 && d.sample_format == 3 && bits != 8;
}

namespace {

// Horizontal differencing of one row of n samples of T, sample by sample (stride spp),
// modulo 2^bits: what libtiff's encoder stores. A forward loop into another buffer, which
// the compiler vectorizes (the sum costs about as much as this).
template <class T>
void difference_row(const uint8_t* __restrict row, size_t n, size_t spp, uint8_t* __restrict out) {
    const size_t head = std::min(n, spp);
    std::memcpy(out, row, head * sizeof(T));
    for (size_t i = head; i < n; ++i) {
        T a, b;
        std::memcpy(&a, row + i * sizeof(T), sizeof(T));
        std::memcpy(&b, row + (i - spp) * sizeof(T), sizeof(T));
        const T d = T(a - b);
        std::memcpy(out + i * sizeof(T), &d, sizeof(T));
    }
}

}  // namespace

uint32_t tile_adler32(const TiffTileIndex::Directory& d, const uint8_t* texels, size_t row_stride) {
    const size_t spp = size_t(d.samples_per_pixel);
    const size_t bps = size_t(d.bits_per_sample / 8);
    const size_t n = size_t(d.tile_width) * spp;  // samples a row
    const size_t row_bytes = n * bps;
    thread_local std::vector<uint8_t> out;
    out.resize(row_bytes);
    uLong sum = adler32(0L, Z_NULL, 0);
    for (int y = 0; y < d.tile_height; ++y) {
        const uint8_t* row = texels + size_t(y) * row_stride;
        const uint8_t* hashed = out.data();
        if (d.predictor == 1) {
            hashed = row;  // the bytes as inflated (little-endian file and host)
        } else if (d.predictor == 2) {
            if (bps == 1)
                difference_row<uint8_t>(row, n, spp, out.data());
            else if (bps == 2)
                difference_row<uint16_t>(row, n, spp, out.data());
            else
                difference_row<uint32_t>(row, n, spp, out.data());
        } else {
            // Floating point: each sample's bytes split into planes, most significant plane
            // first, then the row of planes differenced byte by byte (stride spp).
            for (size_t i = 0; i < n; ++i)
                for (size_t b = 0; b < bps; ++b) out[(bps - 1 - b) * n + i] = row[i * bps + b];
            for (size_t i = row_bytes; i-- > spp;) out[i] = uint8_t(out[i] - out[i - spp]);
        }
        sum = adler32(sum, hashed, uInt(row_bytes));
    }
    return uint32_t(sum);
}

std::string check_tile_adler32(int fd, const TiffTileIndex::Directory& d, size_t tile,
                               uint32_t sum) {
    if (tile >= d.offsets.size()) return "tile " + std::to_string(tile) + " is not in the file";
    const uint64_t count = d.counts[tile], at = d.offsets[tile];
    if (count < 6) return "the tile's deflate data ends early";
    uint8_t head[2], tail[4];
    if (::pread(fd, head, 2, off_t(at)) != 2 || ::pread(fd, tail, 4, off_t(at + count - 4)) != 4)
        return "tile data past the end of the file";
    // CMF: deflate (8) with a window of at most 32 KiB; FLG: the header a multiple of 31,
    // no preset dictionary (TIFF's streams have none).
    if ((head[0] & 0x0f) != 8 || (head[0] >> 4) > 7 || ((head[0] << 8) | head[1]) % 31 != 0 ||
        (head[1] & 0x20) != 0)
        return "the tile's deflate data is damaged (zlib: incorrect header check)";
    const uint32_t stored = uint32_t(tail[0]) << 24 | uint32_t(tail[1]) << 16 |
                            uint32_t(tail[2]) << 8 | uint32_t(tail[3]);
    if (stored != sum) return "the tile's deflate data is damaged (zlib: incorrect data check)";
    return {};
}

}  // namespace batchtex::detail
