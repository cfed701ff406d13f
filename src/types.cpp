#include "batchtex/types.h"

namespace batchtex {

const char* wrap_name(Wrap w) noexcept {
    switch (w) {
        case Wrap::Black:
            return "black";
        case Wrap::Clamp:
            return "clamp";
        case Wrap::Periodic:
            return "periodic";
        case Wrap::Mirror:
            return "mirror";
    }
    return "?";
}

const char* filter_name(Filter f) noexcept {
    switch (f) {
        case Filter::Point:
            return "point";
        case Filter::Bilinear:
            return "bilinear";
        case Filter::Bicubic:
            return "bicubic";
        case Filter::Trilinear:
            return "trilinear";
        case Filter::Aniso:
            return "aniso";
        case Filter::EWA:
            return "ewa";
    }
    return "?";
}

const char* norm_name(LevelNorm n) noexcept {
    switch (n) {
        case LevelNorm::MaxAbs:
            return "max_abs";
        case LevelNorm::Rms:
            return "rms";
        case LevelNorm::Det:
            return "det";
        case LevelNorm::Svd:
            return "svd";
        case LevelNorm::Auto:
            return "auto";
    }
    return "?";
}

LevelNorm resolved_norm(Filter f, LevelNorm norm) noexcept {
    if (norm != LevelNorm::Auto) return norm;
    return f == Filter::Point || f == Filter::Bicubic ? LevelNorm::Svd : LevelNorm::Rms;
}

Wrap parse_wrap(std::string_view name) {
    for (Wrap w : kAllWraps)
        if (name == wrap_name(w)) return w;
    if (name == "repeat") return Wrap::Periodic;
    throw Error("unknown wrap mode '" + std::string(name) +
                "' (expected black, clamp, periodic or mirror)");
}

Filter parse_filter(std::string_view name) {
    for (Filter f : kAllFilters)
        if (name == filter_name(f)) return f;
    throw Error("unknown filter '" + std::string(name) +
                "' (expected point, bilinear, bicubic, trilinear, aniso or ewa)");
}

LevelNorm parse_norm(std::string_view name) {
    for (LevelNorm n : kAllNorms)
        if (name == norm_name(n)) return n;
    if (name == "auto") return LevelNorm::Auto;
    throw Error("unknown level norm '" + std::string(name) +
                "' (expected auto, max_abs, rms, det or svd)");
}

}  // namespace batchtex
