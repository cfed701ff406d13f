// TextureSet: registration by name, files loaded at once, UDIM tiles on demand.
#include "batchtex/texture_set.h"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>

#include "image/cached_texture.h"

namespace batchtex {

namespace {

constexpr std::string_view kUdimToken = "<UDIM>";
// Tiles 1001 + u + 10 v, u in [0, 10), v in [0, 100): the range the UDIM convention uses.
constexpr int kFirstTile = 1001, kLastTile = 1999;

}  // namespace

int udim_tile(float s, float t) noexcept {
    if (!(s >= 0.0f && s < 10.0f && t >= 0.0f && t < 100.0f)) return 0;
    return kFirstTile + int(std::floor(s)) + 10 * int(std::floor(t));
}

bool is_udim_pattern(std::string_view filename) noexcept {
    return filename.find(kUdimToken) != std::string_view::npos;
}

std::string udim_name(const std::string& pattern, int tile) {
    std::string name = pattern;
    const size_t at = name.find(kUdimToken);
    if (at == std::string::npos) return name;
    return name.replace(at, kUdimToken.size(), std::to_string(tile));
}

struct TextureSet::Impl {
    struct Tile {
        std::string filename;
        std::unique_ptr<MipPyramid> tex;
        std::unique_ptr<detail::CachedTexture> cached;  // in a set with a cache
        bool tried = false;
        std::string error;
    };
    struct Entry {
        std::string name;
        TextureParams params;
        LoadOptions load;
        bool udim = false;
        std::unique_ptr<MipPyramid> tex;                // a plain texture
        std::unique_ptr<detail::CachedTexture> cached;  // a plain texture in a cached set
        // UDIM: the tiles found when it was added (the map never changes after; a Tile's
        // state changes under tile_mutex).
        mutable std::map<int, Tile> tiles;
    };
    std::shared_ptr<TileCache> cache;
    std::vector<std::unique_ptr<Entry>> entries;
    mutable std::mutex tile_mutex;  // guards loading and Tile state
    std::atomic<int> nchannels{0};
    std::atomic<size_t> bytes{0};

    const Entry& entry(TextureHandle h) const {
        if (h >= entries.size())
            throw Error("texture handle " + std::to_string(h) + " is not in the set (size " +
                        std::to_string(entries.size()) + ")");
        return *entries[h];
    }
    void count_channels(int n) {
        int nc = nchannels.load();
        while (n > nc && !nchannels.compare_exchange_weak(nc, n)) {
        }
    }
    void count(const MipPyramid& t) {
        count_channels(t.nchannels());
        bytes += t.bytes();
    }
    TextureHandle push(std::unique_ptr<Entry> e) {
        for (const auto& x : entries)
            if (x->name == e->name) throw Error("texture '" + e->name + "' is already in the set");
        if (e->tex) count(*e->tex);
        entries.push_back(std::move(e));
        return TextureHandle(entries.size() - 1);
    }
};

TextureSet::TextureSet() : impl_(std::make_unique<Impl>()) {}
TextureSet::TextureSet(std::shared_ptr<TileCache> cache) : impl_(std::make_unique<Impl>()) {
    if (!cache) throw Error("TextureSet: the tile cache is null");
    impl_->cache = std::move(cache);
}
TextureSet::~TextureSet() = default;
TextureSet::TextureSet(TextureSet&&) noexcept = default;
TextureSet& TextureSet::operator=(TextureSet&&) noexcept = default;

TextureHandle TextureSet::add(const std::string& name, MipPyramid tex,
                              const TextureParams& params) {
    if (tex.nlevels() == 0) throw Error("texture '" + name + "' is empty");
    auto e = std::make_unique<Impl::Entry>();
    e->name = name;
    e->params = params;
    e->tex = std::make_unique<MipPyramid>(std::move(tex));
    return impl_->push(std::move(e));
}

TextureHandle TextureSet::add_file(const std::string& filename, const LoadOptions& load) {
    return add_file(filename,
                    is_udim_pattern(filename) ? TextureParams::udim_default() : TextureParams{},
                    load);
}

TextureHandle TextureSet::add_file(const std::string& filename, const TextureParams& params,
                                   const LoadOptions& load) {
    auto e = std::make_unique<Impl::Entry>();
    e->name = filename;
    e->params = params;
    e->load = load;
    if (!is_udim_pattern(filename)) {
        if (impl_->cache)
            e->cached = std::make_unique<detail::CachedTexture>(*impl_->cache, filename, load);
        else
            e->tex = std::make_unique<MipPyramid>(load_texture(filename, load));
        return impl_->push(std::move(e));
    }
    // The tiles that exist now; one that is gone when it is first needed is an error then.
    e->udim = true;
    std::error_code ec;
    for (int tile = kFirstTile; tile <= kLastTile; ++tile) {
        std::string f = udim_name(filename, tile);
        if (!std::filesystem::is_regular_file(f, ec)) continue;
        Impl::Tile& t = e->tiles[tile];
        if (impl_->cache)
            t.cached = std::make_unique<detail::CachedTexture>(*impl_->cache, f, load);
        t.filename = std::move(f);
    }
    if (e->tiles.empty())
        throw Error("UDIM texture '" + filename + "': no tile file (" +
                    udim_name(filename, kFirstTile) + " ... " + udim_name(filename, kLastTile) +
                    ") exists");
    return impl_->push(std::move(e));
}

size_t TextureSet::size() const noexcept {
    return impl_->entries.size();
}

TextureHandle TextureSet::find(std::string_view name) const noexcept {
    for (size_t i = 0; i < impl_->entries.size(); ++i)
        if (impl_->entries[i]->name == name) return TextureHandle(i);
    return kNoTexture;
}

const std::string& TextureSet::name(TextureHandle h) const {
    return impl_->entry(h).name;
}

const TextureParams& TextureSet::params(TextureHandle h) const {
    return impl_->entry(h).params;
}

bool TextureSet::is_udim(TextureHandle h) const {
    return impl_->entry(h).udim;
}

const MipPyramid& TextureSet::texture(TextureHandle h) const {
    const Impl::Entry& e = impl_->entry(h);
    if (e.udim) throw Error("texture '" + e.name + "' is a UDIM asset: sample it per tile");
    if (!e.tex) throw Error("texture '" + e.name + "' is read through the tile cache");
    return *e.tex;
}

const std::shared_ptr<TileCache>& TextureSet::cache() const noexcept {
    return impl_->cache;
}

bool TextureSet::is_cached(TextureHandle h) const {
    const Impl::Entry& e = impl_->entry(h);
    return e.cached != nullptr || (e.udim && impl_->cache);
}

void TextureSet::open(TextureHandle h) const {
    const Impl::Entry& e = impl_->entry(h);
    auto open_one = [&](detail::CachedTexture& t) {
        t.open();
        impl_->count_channels(t.nchannels());
    };
    if (e.cached) open_one(*e.cached);
    for (auto& [tile, t] : e.tiles)
        if (t.cached) open_one(*t.cached);
}

detail::CachedTexture* TextureSet::cached(TextureHandle h, int tile) const {
    const Impl::Entry& e = impl_->entry(h);
    if (!e.udim) return e.cached.get();
    auto it = e.tiles.find(tile);
    return it == e.tiles.end() ? nullptr : it->second.cached.get();
}

int TextureSet::nchannels() const noexcept {
    return impl_->nchannels.load();
}

size_t TextureSet::bytes() const noexcept {
    return impl_->bytes.load();
}

const MipPyramid* TextureSet::tile(TextureHandle h, int tile, std::string* error) const {
    const Impl::Entry& e = impl_->entry(h);
    auto it = e.tiles.find(tile);
    if (it == e.tiles.end()) return nullptr;  // no file: a hole in the asset
    std::lock_guard<std::mutex> lock(impl_->tile_mutex);
    Impl::Tile& t = it->second;
    if (!t.tried) {
        t.tried = true;
        try {
            t.tex = std::make_unique<MipPyramid>(load_texture(t.filename, e.load));
            impl_->count(*t.tex);
        } catch (const Error& err) {
            t.error = err.what();
        } catch (const std::exception& err) {
            t.error = "cannot read '" + t.filename + "': " + err.what();
        }
    }
    if (!t.tex && error) *error = t.error;
    return t.tex.get();
}

}  // namespace batchtex
