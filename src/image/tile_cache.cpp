// The tile cache: textures read on demand, 64x64 tiles at a time, under one byte cap
// (docs/tile-cache.md). Each texture is one anonymous mapping laid out as a tiled pyramid;
// a resident tile is written in place and an evicted one's pages are dropped, so the page
// table is the tile indirection and the kernels address tiles by arithmetic.
#include "batchtex/tile_cache.h"

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <fcntl.h>
#include <functional>
#include <list>
#include <mutex>
#include <string>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <utility>
#include <vector>

#include "base/parallel.h"
#include "image/cached_texture.h"
#include "image/texture_input.h"
#include "image/tiff_tiles.h"

namespace batchtex {

namespace detail {

namespace {

size_t page_size() {
    static const size_t p = size_t(sysconf(_SC_PAGESIZE));
    return p;
}

// What identifies the file at a path: a replaced or rewritten file differs in one of these.
struct FileIdentity {
    dev_t dev = 0;
    ino_t ino = 0;
    off_t size = 0;
    timespec mtime{};
    bool operator==(const FileIdentity& o) const {
        return dev == o.dev && ino == o.ino && size == o.size && mtime.tv_sec == o.mtime.tv_sec &&
               mtime.tv_nsec == o.mtime.tv_nsec;
    }
};

// The file's identity, or errno.
int file_identity(const std::string& path, FileIdentity& id) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) return errno;
    id.dev = st.st_dev, id.ino = st.st_ino, id.size = st.st_size, id.mtime = st.st_mtim;
    return 0;
}

bool out_of_descriptors(int err) {
    return err == EMFILE || err == ENFILE;
}

// The tiles of a list, ascending, each once (a list already so, as the sampler's lists of a
// whole texture are, is only copied).
std::vector<uint32_t> distinct_sorted(const uint32_t* tiles, size_t n) {
    std::vector<uint32_t> v(tiles, tiles + n);
    if (std::adjacent_find(v.begin(), v.end(), std::greater_equal<>()) != v.end()) {
        std::sort(v.begin(), v.end());
        v.erase(std::unique(v.begin(), v.end()), v.end());
    }
    return v;
}

}  // namespace

// An owned descriptor.
class Fd {
  public:
    Fd() = default;
    explicit Fd(int fd) : fd_(fd) {}
    Fd(Fd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
    Fd& operator=(Fd&& o) noexcept {
        std::swap(fd_, o.fd_);
        return *this;
    }
    ~Fd() {
        if (fd_ >= 0) ::close(fd_);
    }
    int get() const noexcept { return fd_; }

  private:
    int fd_ = -1;
};

// One open file: OIIO's reader, and for a checked TIFF our own descriptor of the same file
// (the tiles' deflate streams are read through it).
struct FileHandle {
    std::unique_ptr<OIIO::ImageInput> in;
    Fd fd;
};

struct TileKey {
    CachedTextureImpl* tex;
    uint32_t tile;
};

enum class TileState : uint8_t { Absent, Loading, Resident };

struct TileSlot {
    TileState state = TileState::Absent;
    bool in_lru = false;
    // Evicted, its pages not yet dropped (by the call that evicted it, outside the lock):
    // a read of the tile must wait for the drop, or the drop would zero the new texels.
    bool dropping = false;
    uint32_t pins = 0;
    // Its links in the LRU list while in it, and the texture it is a tile of.
    TileSlot* lru_prev = nullptr;
    TileSlot* lru_next = nullptr;
    CachedTextureImpl* owner = nullptr;
};

// The unpinned resident tiles of every texture, most recently used first: a list linked
// through the tiles' own slots, so that pinning and unpinning allocate nothing (under the
// cache's lock).
class TileLru {
  public:
    TileLru() { head_.lru_prev = head_.lru_next = &head_; }
    TileLru(const TileLru&) = delete;
    TileLru& operator=(const TileLru&) = delete;
    bool empty() const noexcept { return head_.lru_next == &head_; }
    TileSlot& back() noexcept { return *head_.lru_prev; }
    void push_front(TileSlot& s) noexcept {
        s.lru_prev = &head_;
        s.lru_next = head_.lru_next;
        head_.lru_next->lru_prev = &s;
        head_.lru_next = &s;
        s.in_lru = true;
    }
    void erase(TileSlot& s) noexcept {
        s.lru_prev->lru_next = s.lru_next;
        s.lru_next->lru_prev = s.lru_prev;
        s.lru_prev = s.lru_next = nullptr;
        s.in_lru = false;
    }

  private:
    TileSlot head_;
};

// The state every texture of one TileCache shares, under one mutex: the counters, the LRU
// list of unpinned resident tiles and the idle file handles.
class TileCacheState {
  public:
    TileCacheState(size_t max_bytes, int max_open_files)
        : max_bytes_(max_bytes), max_open_files_(size_t(std::max(1, max_open_files))) {}

    const size_t max_bytes_;
    const size_t max_open_files_;
    std::atomic<int> read_threads_{0};
    std::atomic<bool> check_deflate_{true};

    std::mutex mu_;
    std::condition_variable tile_done_;      // a tile finished reading (or failed)
    std::condition_variable handle_free_;    // a handle became idle or was closed
    std::condition_variable tiles_dropped_;  // evicted tiles' pages were dropped
    TileCacheStats stats_;
    TileLru lru_;
    struct IdleHandle {
        CachedTextureImpl* owner;
        FileHandle h;
    };
    std::list<IdleHandle> idle_;  // most recently used first

    // Under mu_: evicts the least recently used unpinned tiles until `more` bytes fit
    // under the cap (or none is left), then counts them resident. The evicted tiles are
    // added to `victims`, marked dropping: the caller drops their pages (drop_tiles) once
    // it has let go of mu_, before anything else.
    void reserve(size_t more, std::vector<TileKey>& victims);
    // Under mu_: evicts until resident bytes are under the cap or nothing is unpinned.
    void evict_to_cap(std::vector<TileKey>& victims) { reserve(0, victims); }
    // Not under mu_: gives the victims' pages back to the system, a run of consecutive
    // tiles of one texture (one range of its mapping) per madvise, then clears their
    // dropping marks. Runs outside the lock: dropping pages costs microseconds a tile (the
    // kernel frees them and flushes the other cores' TLBs), which under the lock kept every
    // other thread of the cache waiting.
    void drop_tiles(std::vector<TileKey>& victims);

    // A handle slot for `owner`: an idle handle of owner's (returned in `reuse`), or room
    // for one more open file (counted open; the caller opens it or gives the slot back).
    // Closes idle handles of other files, least recently used first, or waits for one.
    FileHandle take_handle(std::unique_lock<std::mutex>& lk, CachedTextureImpl* owner) {
        for (;;) {
            for (auto it = idle_.begin(); it != idle_.end(); ++it)
                if (it->owner == owner) {
                    FileHandle h = std::move(it->h);
                    idle_.erase(it);
                    return h;
                }
            if (stats_.open_files < max_open_files_) {
                ++stats_.open_files;
                return {};
            }
            if (!idle_.empty()) {
                FileHandle victim = std::move(idle_.back().h);
                idle_.pop_back();
                --stats_.open_files;
                lk.unlock();
                victim = {};
                lk.lock();
                continue;
            }
            handle_free_.wait(lk);
        }
    }
    // Under mu_: a handle back to the idle list, or (null) a slot given back.
    void give_handle(CachedTextureImpl* owner, FileHandle h) {
        if (h.in)
            idle_.push_front({owner, std::move(h)});
        else
            --stats_.open_files;
        handle_free_.notify_all();
    }
    // Closes every idle handle (an EMFILE from the OS: free descriptors, then retry).
    void close_idle(std::unique_lock<std::mutex>& lk) {
        std::list<IdleHandle> closing;
        closing.swap(idle_);
        stats_.open_files -= closing.size();
        lk.unlock();
        closing.clear();
        lk.lock();
        handle_free_.notify_all();
    }
};

// Where a flat tile lies: level, tile column and row.
struct TilePos {
    int level, tx, ty;
};

class CachedTextureImpl {
  public:
    CachedTextureImpl(CachedTexture& tex, std::shared_ptr<TileCacheState> cache,
                      const LoadOptions& opt)
        : tex_(tex), cache_(std::move(cache)), opt_(opt) {}
    ~CachedTextureImpl();

    CachedTexture& tex_;
    std::shared_ptr<TileCacheState> cache_;
    LoadOptions opt_;

    std::mutex open_mu_;
    bool open_failed_ = false;
    std::string open_error_;

    // After open: the file's description (no handle) for the conversion, each level's
    // file tile size and alpha channel, and the file identity at open.
    TextureInput input_;
    struct FileLevel {
        int tile_w, tile_h, alpha;
    };
    std::vector<FileLevel> file_levels_;
    FileIdentity identity_;
    size_t backing_bytes_ = 0;
    bool check_deflate_ = false;  // a deflate TIFF: each tile's stream checked
    TiffTileIndex tiff_;
    // Per level: its deflate tiles are checked by their Adler-32, rebuilt from the texels
    // read (read in the file's own type, every channel); else inflated again to the end.
    std::vector<char> sum_levels_;
    // Off once a rebuilt sum missed on a stream that inflates whole (the texels are not
    // libtiff's bytes, for a reason not foreseen): the full inflate from then on.
    std::atomic<bool> sum_check_{true};
    std::atomic<size_t> tiles_summed_{0}, tiles_reinflated_{0}, sum_rebuild_misses_{0};

    // Under the cache's mutex.
    std::vector<TileSlot> slots_;
    size_t dropping_ = 0;     // tiles marked dropping
    bool changed_ = false;    // the file at the path is no longer the one opened
    std::string last_error_;  // the last failed read's message

    void open();
    void map_storage();
    TilePos position(uint32_t tile) const;
    uint8_t* tile_ptr(uint32_t tile) const {
        return tex_.storage_ + tex_.levels_.tile_offset(tile) * texel_format_size(tex_.format_);
    }
    // Opens a new ImageInput (the caller holds a slot): identity check, one retry after
    // closing idle handles on EMFILE. Empty string on success.
    std::string open_handle(FileHandle& h);
    // Reads one tile into place (no lock held). Empty string on success; bytes decoded.
    std::string read_tile(uint32_t tile, size_t& bytes_read);
    // Whether d's tiles, as this texture reads them, are libtiff's texels unchanged (the
    // file's own type, every channel, no colour conversion) and their sum rebuildable.
    bool sums_from_texels(const TiffTileIndex& index, const TiffTileIndex::Directory& d) const;
    void acquire(const uint32_t* tiles, size_t n, AcquireResult& result);
    void release(const uint32_t* tiles, size_t n);
};

void TileCacheState::reserve(size_t more, std::vector<TileKey>& victims) {
    while (stats_.resident_bytes + more > max_bytes_ && !lru_.empty()) {
        TileSlot& s = lru_.back();
        lru_.erase(s);
        const TileKey k{s.owner, uint32_t(&s - s.owner->slots_.data())};
        s.state = TileState::Absent;
        s.dropping = true;
        ++k.tex->dropping_;
        victims.push_back(k);
        stats_.resident_bytes -= k.tex->tex_.tile_bytes();
        ++stats_.evictions;
    }
    stats_.resident_bytes += more;
    stats_.peak_bytes = std::max(stats_.peak_bytes, stats_.resident_bytes);
}

void TileCacheState::drop_tiles(std::vector<TileKey>& victims) {
    if (victims.empty()) return;
    std::sort(victims.begin(), victims.end(), [](const TileKey& a, const TileKey& b) {
        return a.tex != b.tex ? std::less<>()(a.tex, b.tex) : a.tile < b.tile;
    });
    // Runs of consecutive tiles of one texture, at most kDropRun tiles each: [b, e) of victims.
    constexpr size_t kDropRun = 64;
    std::vector<std::pair<size_t, size_t>> runs;
    for (size_t b = 0; b < victims.size();) {
        size_t e = b + 1;
        while (e < victims.size() && e - b < kDropRun && victims[e].tex == victims[b].tex &&
               victims[e].tile == victims[e - 1].tile + 1)
            ++e;
        runs.push_back({b, e});
        b = e;
    }
    // Tiles are whole pages (4 KiB multiples, page-aligned) and consecutive tiles are
    // adjacent: a run's memory goes back to the system and reads zero until read again.
    // Many runs are dropped in parallel (a drop never waits on anything).
    auto drop = [&](size_t r) {
        CachedTextureImpl* tex = victims[runs[r].first].tex;
        const size_t tile_bytes = tex->tex_.tile_bytes();
        const size_t bytes = (runs[r].second - runs[r].first) * tile_bytes;
        uint8_t* p = tex->tile_ptr(victims[runs[r].first].tile);
        if (tile_bytes % page_size() == 0)
            ::madvise(p, bytes, MADV_DONTNEED);
        else
            std::memset(p, 0, bytes);
    };
    base::parallel_tasks(runs.size(), runs.size() < 4 ? 1 : read_threads_.load(), drop);
    {
        std::lock_guard<std::mutex> lk(mu_);
        for (const TileKey& k : victims) {
            k.tex->slots_[k.tile].dropping = false;
            --k.tex->dropping_;
        }
        tiles_dropped_.notify_all();
    }
    victims.clear();
}

CachedTextureImpl::~CachedTextureImpl() {
    std::list<TileCacheState::IdleHandle> closing;
    {
        std::unique_lock<std::mutex> lk(cache_->mu_);
        // A call on another texture may be dropping tiles of this one, which it evicted.
        cache_->tiles_dropped_.wait(lk, [&] { return dropping_ == 0; });
        TileCacheStats& st = cache_->stats_;
        if (!tex_.whole_backing_) {
            for (TileSlot& s : slots_) {
                if (s.in_lru) cache_->lru_.erase(s);
                if (s.state != TileState::Absent) st.resident_bytes -= tex_.tile_bytes();
                if (s.pins) --st.pinned_tiles;
            }
        } else {
            st.backing_bytes -= backing_bytes_;
            --st.backing_textures;
        }
        for (auto it = cache_->idle_.begin(); it != cache_->idle_.end();) {
            if (it->owner == this) {
                auto next = std::next(it);
                closing.splice(closing.end(), cache_->idle_, it);
                --st.open_files;
                it = next;
            } else {
                ++it;
            }
        }
        cache_->handle_free_.notify_all();
    }
    closing.clear();
    if (tex_.storage_) ::munmap(tex_.storage_, tex_.storage_bytes_);
}

void CachedTextureImpl::map_storage() {
    const size_t es = texel_format_size(tex_.format_);
    const size_t bytes = (tex_.levels_.values() + MipPyramid::kTailPadding) * es;
    const size_t mapped = (bytes + page_size() - 1) / page_size() * page_size();
    void* p = ::mmap(nullptr, mapped, PROT_READ | PROT_WRITE,
                     MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED)
        throw Error("cannot load '" + tex_.filename_ + "': cannot map " + std::to_string(mapped) +
                    " bytes of address space for its tiles: " + std::strerror(errno));
    tex_.storage_ = static_cast<uint8_t*>(p);
    tex_.storage_bytes_ = mapped;
}

void CachedTextureImpl::open() {
    std::lock_guard<std::mutex> open_lk(open_mu_);
    if (tex_.opened_.load(std::memory_order_relaxed)) return;
    if (open_failed_) throw Error(open_error_);
    const std::string& filename = tex_.filename_;
    try {
        if (const int err = file_identity(filename, identity_))
            throw Error("cannot load '" + filename + "': " + std::strerror(err));
        // The header read takes a slot of max_open_files (no idle handle of this file
        // exists before open); its handle then stays for the tiles. The slot goes back on
        // any exit.
        struct Slot {
            CachedTextureImpl* owner;
            bool held = true;
            void give(FileHandle h) {
                if (!held) return;
                std::lock_guard<std::mutex> lk(owner->cache_->mu_);
                owner->cache_->give_handle(owner, std::move(h));
                held = false;
            }
            ~Slot() { give({}); }
        };
        {
            std::unique_lock<std::mutex> lk(cache_->mu_);
            cache_->take_handle(lk, this);
        }
        Slot slot{this};
        // Out of descriptors (EMFILE): the idle handles are closed and the open retried
        // once; OIIO's own message would not tell this apart.
        Fd own;
        for (int attempt = 0;; ++attempt) {
            own = Fd(::open(filename.c_str(), O_RDONLY | O_CLOEXEC));
            const int err = own.get() < 0 ? errno : 0;
            if (own.get() >= 0 || !out_of_descriptors(err)) break;
            if (attempt == 1) throw Error("cannot load '" + filename + "': " + std::strerror(err));
            std::unique_lock<std::mutex> lk(cache_->mu_);
            cache_->close_idle(lk);
        }
        input_ = open_texture_input(filename, opt_, OpenFor::Tiles);
        {
            std::lock_guard<std::mutex> lk(cache_->mu_);
            ++cache_->stats_.file_opens;
        }
        const OIIO::ImageSpec& s0 = input_.spec;
        const TiledLevels levels(s0.width, s0.height, input_.nchannels);
        // Tile by tile needs the file's own levels, every one tiled, down to 1x1.
        bool tileable = opt_.use_file_mips && input_.nlevels == levels.nlevels();
        for (int m = 0; tileable && m < input_.nlevels; ++m) {
            if (!input_.in->seek_subimage(0, m)) {
                tileable = false;
                break;
            }
            const OIIO::ImageSpec& ls = input_.in->spec();
            if (ls.tile_width < 1 || ls.tile_height < 1 || ls.tile_depth > 1) tileable = false;
            file_levels_.push_back({ls.tile_width, ls.tile_height, ls.alpha_channel});
        }
        if (levels.tiles() > size_t(UINT32_MAX))
            throw Error("cannot load '" + filename + "': " + std::to_string(levels.tiles()) +
                        " tiles, more than a 32-bit tile index holds");
        if (tileable && own.get() >= 0 && std::string(input_.in->format_name()) == "tiff") {
            // Deflate tiles are checked to the end of their streams, when the directories
            // are the levels as OIIO reads them (else unchecked: libtiff's own errors only).
            TiffTileIndex index;
            std::string why;
            bool match = read_tiff_tile_index(own.get(), index, why) &&
                         index.directories.size() >= size_t(input_.nlevels);
            bool deflate = false;
            for (int m = 0; match && m < input_.nlevels; ++m) {
                const TiffTileIndex::Directory& d = index.directories[size_t(m)];
                match = d.width == levels.width(m) && d.height == levels.height(m) &&
                        d.tile_width == file_levels_[size_t(m)].tile_w &&
                        d.tile_height == file_levels_[size_t(m)].tile_h;
                deflate = deflate || d.deflate();
            }
            if (match && deflate) {
                index.directories.resize(size_t(input_.nlevels));
                tiff_ = std::move(index);
                check_deflate_ = true;
                sum_levels_.assign(size_t(input_.nlevels), 0);
                for (int m = 0; m < input_.nlevels; ++m)
                    sum_levels_[size_t(m)] = sums_from_texels(tiff_, tiff_.directories[size_t(m)]);
            }
        }
        if (!check_deflate_) own = Fd();
        if (tileable) {
            tex_.levels_ = levels;
            tex_.format_ = input_.format;
            tex_.srgb_channels_ = input_.srgb_channels;
            map_storage();
            {
                std::lock_guard<std::mutex> lk(cache_->mu_);
                slots_.resize(levels.tiles());
                for (TileSlot& s : slots_) s.owner = this;
            }
            slot.give({std::move(input_.in), std::move(own)});
        } else {
            // Scanline, a partial chain, or built mips: loaded whole, as load_texture
            // would, and held outside the cap (its own handle, still counted open).
            input_.in.reset();
            const MipPyramid p = load_texture(filename, opt_);
            slot.give({});
            tex_.levels_ = TiledLevels(p.width(), p.height(), p.nchannels());
            tex_.format_ = p.format();
            tex_.srgb_channels_ = p.srgb_channels();
            tex_.whole_backing_ = true;
            map_storage();
            const size_t es = texel_format_size(p.format());
            const int nc = p.nchannels();
            for (int l = 0; l < p.nlevels(); ++l) {
                const ImageView v = p.level(l);
                const uint8_t* src = static_cast<const uint8_t*>(v.raw);
                const int tx = tex_.levels_.tiles_x(l);
                for (int y = 0; y < v.height; ++y)
                    for (int x0 = 0; x0 < v.width; x0 += kTileSize) {
                        const int run = std::min(kTileSize, v.width - x0);
                        std::memcpy(tex_.storage_ +
                                        (tex_.levels_.offset(l) + tiled_index(tx, x0, y, nc)) * es,
                                    src + (size_t(y) * v.width + x0) * nc * es,
                                    size_t(run) * nc * es);
                    }
            }
            backing_bytes_ = tex_.levels_.values() * es;
            std::lock_guard<std::mutex> lk(cache_->mu_);
            cache_->stats_.backing_bytes += backing_bytes_;
            ++cache_->stats_.backing_textures;
            ++cache_->stats_.file_opens;  // load_texture's own
        }
    } catch (const Error& e) {
        open_failed_ = true;
        open_error_ = e.what();
        throw;
    } catch (const std::exception& e) {
        open_failed_ = true;
        open_error_ = "cannot load '" + filename + "': " + e.what();
        throw Error(open_error_);
    }
    tex_.opened_.store(true, std::memory_order_release);
}

TilePos CachedTextureImpl::position(uint32_t tile) const {
    const TiledLevels& lv = tex_.levels_;
    int l = 0;
    while (l + 1 < lv.nlevels() && lv.tile_index(l + 1, 0, 0) <= tile) ++l;
    const size_t within = tile - lv.tile_index(l, 0, 0);
    return {l, int(within % size_t(lv.tiles_x(l))), int(within / size_t(lv.tiles_x(l)))};
}

std::string CachedTextureImpl::open_handle(FileHandle& h) {
    const std::string& filename = tex_.filename_;
    for (int attempt = 0;; ++attempt) {
        // Our own open first: it tells EMFILE apart from OIIO's other failures (and is the
        // descriptor a checked TIFF's tiles are read through).
        Fd own(::open(filename.c_str(), O_RDONLY | O_CLOEXEC));
        const bool own_failed = own.get() < 0;
        int err = own_failed ? errno : 0;
        if (!own_failed) {
            if (!check_deflate_) own = Fd();
            h.in = open_image_input(filename);
            if (!h.in) err = errno;
        }
        if (h.in) {
            h.fd = std::move(own);
            std::lock_guard<std::mutex> lk(cache_->mu_);
            ++cache_->stats_.file_opens;
            return {};
        }
        own = Fd();
        if (attempt == 0 && out_of_descriptors(err)) {
            std::unique_lock<std::mutex> lk(cache_->mu_);
            cache_->close_idle(lk);
            continue;
        }
        if (own_failed || out_of_descriptors(err))
            return "cannot read '" + filename + "': " + std::strerror(err);
        return "cannot read '" + filename + "': " + oiio_error(nullptr);
    }
}

std::string CachedTextureImpl::read_tile(uint32_t tile, size_t& bytes_read) {
    const std::string& filename = tex_.filename_;
    {
        FileIdentity now;
        const int err = file_identity(filename, now);
        std::lock_guard<std::mutex> lk(cache_->mu_);
        if (err) return "cannot read '" + filename + "': " + std::strerror(err);
        if (!(now == identity_)) changed_ = true;
        if (changed_)
            return "cannot read '" + filename +
                   "': the file changed since it was opened (size, time or inode differ); its "
                   "missing tiles are not read";
    }
    FileHandle h;
    {
        std::unique_lock<std::mutex> lk(cache_->mu_);
        h = cache_->take_handle(lk, this);
    }
    if (!h.in) {
        const std::string err = open_handle(h);
        if (!err.empty()) {
            std::lock_guard<std::mutex> lk(cache_->mu_);
            cache_->give_handle(this, {});
            return err;
        }
    }
    OIIO::ImageInput* in = h.in.get();
    const TilePos p = position(tile);
    const FileLevel& fl = file_levels_[size_t(p.level)];
    const int nc = tex_.levels_.nchannels();
    const int lw = tex_.levels_.width(p.level), lh = tex_.levels_.height(p.level);
    const int x0 = p.tx * kTileSize, x1 = std::min(x0 + kTileSize, lw);
    const int y0 = p.ty * kTileSize, y1 = std::min(y0 + kTileSize, lh);
    // The file's tiles covering ours (OIIO reads whole file tiles): a larger file tile is
    // read whole and cut, smaller ones are read together.
    const int fx0 = x0 / fl.tile_w * fl.tile_w, fy0 = y0 / fl.tile_h * fl.tile_h;
    const int fx1 = std::min(lw, (x1 + fl.tile_w - 1) / fl.tile_w * fl.tile_w);
    const int fy1 = std::min(lh, (y1 + fl.tile_h - 1) / fl.tile_h * fl.tile_h);
    const OIIO::TypeDesc type = input_.read_type();
    const size_t rs = type.size();
    const size_t region_values = size_t(fx1 - fx0) * size_t(fy1 - fy0) * size_t(nc);
    thread_local std::vector<uint8_t> buf;
    thread_local std::vector<float> scratch;
    buf.resize(region_values * rs);
    scratch.resize(size_t(kTileSize) * size_t(nc));
    OIIO::geterror();  // the thread's global error, cleared: only this read's is looked at
    bool ok = in->read_tiles(0, p.level, fx0, fx1, fy0, fy1, 0, 1, 0, nc, type, buf.data());
    std::string why;
    // A corrupt tile: libtiff's decode error makes read_tiles return false, the message on
    // the input. The error flags count too, should a reader report an error and return true.
    if (!ok || in->has_error() || OIIO::has_error()) {
        why = oiio_error(in->has_error() ? in : nullptr);
        ok = false;
    }
    // libtiff may decode a damaged deflate stream to other bytes without an error (it stops
    // before zlib's checksum): each file tile's Adler-32 is checked, of the bytes rebuilt
    // from the texels read where they can be (a whole file tile, in the file's own type),
    // else by inflating its stream again to the end. A rebuilt sum that misses is confirmed
    // by the full inflate before the tile fails.
    if (ok && check_deflate_ && cache_->check_deflate_.load(std::memory_order_relaxed)) {
        const TiffTileIndex::Directory& d = tiff_.directories[size_t(p.level)];
        const int across = (lw + fl.tile_w - 1) / fl.tile_w;
        const size_t region_row = size_t(fx1 - fx0) * size_t(nc) * rs;
        for (int fy = fy0; ok && fy < fy1; fy += fl.tile_h)
            for (int fx = fx0; ok && fx < fx1; fx += fl.tile_w) {
                if (!d.deflate()) continue;
                const size_t k = size_t(fy / fl.tile_h) * size_t(across) + size_t(fx / fl.tile_w);
                // An edge tile's padding past the level is not in what OIIO returns.
                const bool whole = fx + fl.tile_w <= lw && fy + fl.tile_h <= lh;
                if (whole && sum_levels_[size_t(p.level)] &&
                    sum_check_.load(std::memory_order_relaxed)) {
                    const uint8_t* texels =
                        buf.data() + size_t(fy - fy0) * region_row + size_t(fx - fx0) * nc * rs;
                    why = check_tile_adler32(h.fd.get(), d, k, tile_adler32(d, texels, region_row));
                    if (why.empty()) {
                        tiles_summed_.fetch_add(1, std::memory_order_relaxed);
                        continue;
                    }
                }
                why = check_deflate_tile(h.fd.get(), d, k);
                tiles_reinflated_.fetch_add(1, std::memory_order_relaxed);
                if (whole && why.empty() && sum_levels_[size_t(p.level)] &&
                    sum_check_.exchange(false)) {
                    sum_rebuild_misses_.fetch_add(1, std::memory_order_relaxed);
                }
                ok = why.empty();
            }
    }
    if (!ok) {
        // The handle's state is unknown after a failed read: closed, not kept.
        h = {};
        std::lock_guard<std::mutex> lk(cache_->mu_);
        cache_->give_handle(this, {});
        return "cannot read '" + filename + "': mip level " + std::to_string(p.level) + " tile (" +
               std::to_string(p.tx) + ", " + std::to_string(p.ty) + "): " + why;
    }
    const size_t es = texel_format_size(tex_.format_);
    uint8_t* dst = tile_ptr(tile);
    const size_t row_values = size_t(x1 - x0) * size_t(nc);
    for (int y = y0; y < y1; ++y) {
        const uint8_t* src =
            buf.data() + ((size_t(y - fy0) * size_t(fx1 - fx0) + size_t(x0 - fx0)) * nc) * rs;
        uint8_t* row = dst + size_t(y - y0) * kTileSize * nc * es;
        store_read_values(input_, fl.alpha, src, row_values, row, scratch.data());
        // Edge tiles are padded with zeros (the pages may hold an earlier tile's bytes only
        // if eviction could not drop them).
        std::memset(row + row_values * es, 0, (size_t(kTileSize) * nc - row_values) * es);
    }
    for (int y = y1; y < y0 + kTileSize; ++y)
        std::memset(dst + size_t(y - y0) * kTileSize * nc * es, 0, size_t(kTileSize) * nc * es);
    bytes_read = region_values * rs;
    std::lock_guard<std::mutex> lk(cache_->mu_);
    cache_->give_handle(this, std::move(h));
    return {};
}

bool CachedTextureImpl::sums_from_texels(const TiffTileIndex& index,
                                         const TiffTileIndex::Directory& d) const {
    // The buffer OIIO fills is libtiff's texels when read in the file's own type (read_type:
    // raw formats' own, else float, which a float file is read in unchanged); any decode
    // (sRGB) comes after, from that buffer.
    if (!tile_sum_rebuildable(index, d)) return false;
    if (d.samples_per_pixel != input_.nchannels || d.samples_per_pixel != input_.spec.nchannels)
        return false;
    if (d.photometric != 1 && d.photometric != 2) return false;  // grey or RGB: no conversion
    OIIO::TypeDesc file_type = OIIO::TypeDesc::UNKNOWN;
    const int bits = d.bits_per_sample;
    if (d.sample_format == 3)
        file_type = bits == 16 ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT;
    else if (d.sample_format == 1)
        file_type = bits == 8    ? OIIO::TypeDesc::UINT8
                    : bits == 16 ? OIIO::TypeDesc::UINT16
                                 : OIIO::TypeDesc::UINT32;
    else if (d.sample_format == 2)
        file_type = bits == 8    ? OIIO::TypeDesc::INT8
                    : bits == 16 ? OIIO::TypeDesc::INT16
                                 : OIIO::TypeDesc::INT32;
    return file_type == input_.read_type();
}

void CachedTextureImpl::acquire(const uint32_t* tiles, size_t n, AcquireResult& result) {
    result.clear();
    const std::vector<uint32_t> want = distinct_sorted(tiles, n);
    if (want.empty()) return;
    try {
        open();
    } catch (const Error& e) {
        result.failed = want;
        result.errors.push_back(e.what());
        std::lock_guard<std::mutex> lk(cache_->mu_);
        cache_->stats_.failed_tiles += want.size();
        return;
    }
    const size_t ntiles = tex_.levels_.tiles();
    if (want.back() >= ntiles)
        throw Error("TileCache: tile " + std::to_string(want.back()) + " of '" + tex_.filename_ +
                    "' is out of range (it has " + std::to_string(ntiles) + " tiles)");
    TileCacheState& c = *cache_;
    if (tex_.whole_backing_) {
        std::lock_guard<std::mutex> lk(c.mu_);
        c.stats_.hits += want.size();
        return;
    }
    const size_t tb = tex_.tile_bytes();
    std::vector<uint32_t> to_read, to_wait;
    std::vector<TileKey> victims;
    bool wait_drops = false;
    {
        std::lock_guard<std::mutex> lk(c.mu_);
        for (uint32_t t : want) {
            TileSlot& s = slots_[t];
            if (s.pins++ == 0) {
                ++c.stats_.pinned_tiles;
                if (s.in_lru) c.lru_.erase(s);
            }
            if (s.state == TileState::Absent) {
                s.state = TileState::Loading;
                ++c.stats_.misses;
                to_read.push_back(t);
                wait_drops = wait_drops || s.dropping;
            } else {
                ++c.stats_.hits;
                if (s.state == TileState::Loading) to_wait.push_back(t);
            }
        }
        c.reserve(to_read.size() * tb, victims);
    }
    // The pages evicted for these tiles go back before they are read (so the memory in use
    // stays within the cap as counted); a tile to read whose own drop (by another call) is
    // still under way is read after it.
    c.drop_tiles(victims);
    if (wait_drops) {
        std::unique_lock<std::mutex> lk(c.mu_);
        c.tiles_dropped_.wait(lk, [&] {
            for (uint32_t t : to_read)
                if (slots_[t].dropping) return false;
            return true;
        });
    }
    std::vector<std::string> errors(to_read.size());
    base::parallel_tasks(to_read.size(), c.read_threads_.load(std::memory_order_relaxed),
                         [&](size_t i) {
                             const uint32_t t = to_read[i];
                             size_t bytes = 0;
                             std::string err;
                             try {
                                 err = read_tile(t, bytes);
                             } catch (const std::exception& e) {
                                 err = "cannot read '" + tex_.filename_ + "': " + e.what();
                             }
                             std::lock_guard<std::mutex> lk(c.mu_);
                             TileSlot& s = slots_[t];
                             if (err.empty()) {
                                 s.state = TileState::Resident;
                                 ++c.stats_.tiles_read;
                                 c.stats_.bytes_read += bytes;
                             } else {
                                 s.state = TileState::Absent;
                                 c.stats_.resident_bytes -= tb;
                                 last_error_ = err;
                                 errors[i] = std::move(err);
                             }
                             c.tile_done_.notify_all();
                         });
    for (size_t i = 0; i < to_read.size(); ++i)
        if (!errors[i].empty()) {
            result.failed.push_back(to_read[i]);
            if (result.errors.empty()) result.errors.push_back(errors[i]);
        }
    std::unique_lock<std::mutex> lk(c.mu_);
    for (uint32_t t : to_wait) {
        // Pinned, so never evicted: Absent after the wait means its read failed.
        c.tile_done_.wait(lk, [&] { return slots_[t].state != TileState::Loading; });
        if (slots_[t].state == TileState::Absent) {
            result.failed.push_back(t);
            if (result.errors.empty()) result.errors.push_back(last_error_);
        }
    }
    std::sort(result.failed.begin(), result.failed.end());
    c.stats_.failed_tiles += result.failed.size();
}

void CachedTextureImpl::release(const uint32_t* tiles, size_t n) {
    if (!tex_.is_open() || tex_.whole_backing_) return;
    const std::vector<uint32_t> want = distinct_sorted(tiles, n);
    TileCacheState& c = *cache_;
    std::vector<TileKey> victims;
    std::unique_lock<std::mutex> lk(c.mu_);
    for (uint32_t t : want) {
        if (t >= slots_.size() || slots_[t].pins == 0)
            throw Error("TileCache: release of tile " + std::to_string(t) + " of '" +
                        tex_.filename_ + "', which is not pinned");
        TileSlot& s = slots_[t];
        if (--s.pins == 0) {
            --c.stats_.pinned_tiles;
            if (s.state == TileState::Resident) {
                c.lru_.push_front(s);
            }
        }
    }
    // Over the cap only while pinned: the slack ends with the release.
    c.evict_to_cap(victims);
    lk.unlock();
    c.drop_tiles(victims);
}

}  // namespace detail

TileCache::TileCache(size_t max_bytes, int max_open_files)
    : state_(std::make_shared<detail::TileCacheState>(max_bytes, max_open_files)) {}
TileCache::~TileCache() = default;

size_t TileCache::max_bytes() const noexcept {
    return state_->max_bytes_;
}
int TileCache::max_open_files() const noexcept {
    return int(state_->max_open_files_);
}
void TileCache::set_read_threads(int threads) noexcept {
    state_->read_threads_.store(threads, std::memory_order_relaxed);
}
void TileCache::set_check_deflate(bool check) noexcept {
    state_->check_deflate_.store(check, std::memory_order_relaxed);
}
TileCacheStats TileCache::stats() const {
    std::lock_guard<std::mutex> lk(state_->mu_);
    return state_->stats_;
}

namespace detail {

CachedTexture::CachedTexture(const TileCache& cache, std::string filename, const LoadOptions& opt)
    : filename_(std::move(filename)),
      impl_(std::make_unique<CachedTextureImpl>(*this, cache.state(), opt)) {}
CachedTexture::~CachedTexture() = default;

void CachedTexture::open() {
    if (is_open()) return;
    impl_->open();
}
void CachedTexture::acquire(const uint32_t* tiles, size_t n, AcquireResult& result) {
    impl_->acquire(tiles, n, result);
}
void CachedTexture::release(const uint32_t* tiles, size_t n) {
    impl_->release(tiles, n);
}
DeflateCheckCounts CachedTexture::deflate_check_counts() const {
    return {impl_->tiles_summed_.load(), impl_->tiles_reinflated_.load(),
            impl_->sum_rebuild_misses_.load()};
}
bool CachedTexture::resident(uint32_t tile) const {
    if (!is_open()) return false;
    if (whole_backing_) return true;
    std::lock_guard<std::mutex> lk(impl_->cache_->mu_);
    return tile < impl_->slots_.size() && impl_->slots_[tile].state == TileState::Resident;
}

}  // namespace detail

}  // namespace batchtex
