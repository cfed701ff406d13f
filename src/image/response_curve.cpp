// Camera response recovery (Debevec & Malik 1997, "Recovering High Dynamic Range Radiance
// Maps from Photographs"): the least squares for g(z) = ln E + ln t with the hat weighting
// and the second-difference smoothness term, solved in double.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>

#include "batchtex/hdr_merge.h"

namespace batchtex {

double exposure_weight(double code, int max_code, const HdrMergeOptions& opt) noexcept {
    const double lo = dark_level_of(opt) * max_code, hi = opt.saturation_level * max_code;
    if (!(code > lo && code < hi)) return 0.0;
    const double mid = 0.5 * (lo + hi);
    return code <= mid ? (code - lo) / (mid - lo) : (hi - code) / (hi - mid);
}

double ResponseCurve::eval(int c, double code) const noexcept {
    if (linear) {
        return code > 0 ? std::log(code / mid_code()) : -std::numeric_limits<double>::infinity();
    }
    const double u = std::clamp(code, 0.0, double(max_code)) * (knots - 1) / max_code;
    const int b = std::min(int(u), knots - 2);
    const double f = u - b;
    const double* gc = g.data() + size_t(c) * knots;
    return (1 - f) * gc[b] + f * gc[b + 1];
}

namespace {

// Where a code falls between knots: g(z) = (1 - f) g[b] + f g[b + 1].
struct KnotPos {
    int b;
    double f;
};

KnotPos knot_pos(int code, int max_code, int knots) {
    const double u = double(code) * (knots - 1) / max_code;
    const int b = std::min(int(u), knots - 2);
    return {b, u - b};
}

// In-place Cholesky (lower) of the n x n row-major matrix; false if not positive definite
// to working precision.
bool cholesky(std::vector<double>& a, int n) {
    double max_diag = 0;
    for (int i = 0; i < n; ++i) max_diag = std::max(max_diag, a[size_t(i) * n + i]);
    const double tiny = 1e-13 * max_diag;
    for (int j = 0; j < n; ++j) {
        double* rj = a.data() + size_t(j) * n;
        double d = rj[j];
        for (int k = 0; k < j; ++k) d -= rj[k] * rj[k];
        if (!(d > tiny)) return false;
        d = std::sqrt(d);
        rj[j] = d;
        for (int i = j + 1; i < n; ++i) {
            double* ri = a.data() + size_t(i) * n;
            double s = ri[j];
            for (int k = 0; k < j; ++k) s -= ri[k] * rj[k];
            ri[j] = s / d;
        }
    }
    return true;
}

void cholesky_solve(const std::vector<double>& l, int n, std::vector<double>& x) {
    for (int i = 0; i < n; ++i) {
        double s = x[i];
        for (int k = 0; k < i; ++k) s -= l[size_t(i) * n + k] * x[k];
        x[i] = s / l[size_t(i) * n + i];
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = x[i];
        for (int k = i + 1; k < n; ++k) s -= l[size_t(k) * n + i] * x[k];
        x[i] = s / l[size_t(i) * n + i];
    }
}

// Sample pixel locations for one channel: candidates on a regular grid over the image
// (at most ~64k), and for every exposure and every knot bin up to `per_bin` of the
// candidates whose code falls there, evenly spaced in raster order (so the samples cover
// the image and every code each exposure shows). Deterministic: no random numbers.
std::vector<size_t> choose_samples(const std::vector<const Exposure*>& stack, int c, int knots,
                                   int per_bin, const HdrMergeOptions& opt) {
    const Exposure& e0 = *stack[0];
    const size_t npix = size_t(e0.width) * e0.height;
    const int stride = std::max(1, int(std::ceil(std::sqrt(double(npix) / 65536.0))));
    std::vector<size_t> cand;
    for (int y = stride / 2; y < e0.height; y += stride)
        for (int x = stride / 2; x < e0.width; x += stride)
            cand.push_back(size_t(y) * e0.width + x);
    std::vector<char> chosen(cand.size(), 0);
    const int max_code = e0.max_code();
    std::vector<int> count(knots), seen(knots), taken(knots);
    for (const Exposure* e : stack) {
        std::fill(count.begin(), count.end(), 0);
        std::fill(seen.begin(), seen.end(), 0);
        std::fill(taken.begin(), taken.end(), 0);
        auto bin_of = [&](size_t i) {
            const int z = e->codes[cand[i] * e->nchannels + c];
            if (exposure_weight(z, max_code, opt) <= 0) return -1;
            return int(std::lround(double(z) * (knots - 1) / max_code));
        };
        for (size_t i = 0; i < cand.size(); ++i)
            if (int b = bin_of(i); b >= 0) ++count[b];
        for (size_t i = 0; i < cand.size(); ++i) {
            const int b = bin_of(i);
            if (b < 0) continue;
            const int n = count[b], k = taken[b];
            // The k-th pick of a bin of n is its element floor((k + 0.5) n / per_bin).
            if (k < per_bin && k < n && seen[b] == int((k + 0.5) * n / std::min(per_bin, n))) {
                chosen[i] = 1;
                ++taken[b];
            }
            ++seen[b];
        }
    }
    std::vector<size_t> out;
    for (size_t i = 0; i < cand.size(); ++i)
        if (chosen[i]) out.push_back(cand[i]);
    return out;
}

}  // namespace

ResponseCurve recover_response(const std::vector<const Exposure*>& stack,
                               const HdrMergeOptions& opt) {
    if (stack.size() < 2) throw Error("response recovery needs at least 2 exposures");
    const Exposure& e0 = *stack[0];
    const int K = opt.knots;
    if (K < 16 || K > 4096)
        throw Error("response knots " + std::to_string(K) + " not in [16, 4096]");
    if (!(opt.smoothness >= 0) || !std::isfinite(opt.smoothness))
        throw Error("smoothness " + std::to_string(opt.smoothness) + " is not a number >= 0");
    const int max_code = e0.max_code();
    const int per_bin = opt.samples_per_bin > 0 ? opt.samples_per_bin : 2;
    const int J = int(stack.size());
    std::vector<double> lnt(J);
    for (int j = 0; j < J; ++j) lnt[j] = std::log(stack[j]->time);

    ResponseCurve curve;
    curve.nchannels = e0.nchannels;
    curve.knots = K;
    curve.max_code = max_code;
    curve.g.assign(size_t(K) * e0.nchannels, 0.0);
    curve.rms_residual.assign(e0.nchannels, 0.0);
    const int mid = curve.mid_knot();

    // Per-code weights and knot positions (a table: codes are at most 16 bits).
    std::vector<double> w(size_t(max_code) + 1);
    std::vector<KnotPos> pos(size_t(max_code) + 1);
    for (int z = 0; z <= max_code; ++z) {
        w[z] = exposure_weight(z, max_code, opt);
        pos[z] = knot_pos(z, max_code, K);
    }

    for (int c = 0; c < e0.nchannels; ++c) {
        const std::vector<size_t> samples = choose_samples(stack, c, K, per_bin, opt);
        // Normal equations of the data rows w (g(z_ij) - e_i) = w ln t_j, with each sample's
        // e_i = ln E_i eliminated (its block is diagonal): S = Hgg - Hge Hee^-1 Heg.
        std::vector<double> S(size_t(K) * K, 0.0), rhs(K, 0.0);
        std::vector<int> idx;
        std::vector<double> coef, cvec;
        double data_mass = 0;
        size_t used = 0;
        for (size_t p : samples) {
            idx.clear();
            coef.clear();
            double hee = 0, rhs_e = 0;
            int trusted = 0;
            for (int j = 0; j < J; ++j) {
                const int z = stack[j]->codes[p * e0.nchannels + c];
                if (w[z] > 0) ++trusted;
            }
            if (trusted < 2) continue;  // a lone reading only fixes its own ln E
            ++used;
            for (int j = 0; j < J; ++j) {
                const int z = stack[j]->codes[p * e0.nchannels + c];
                const double wz = w[z];
                if (wz <= 0) continue;
                const double w2 = wz * wz;
                const KnotPos kp = pos[z];
                const int kk[2] = {kp.b, kp.b + 1};
                const double aa[2] = {1 - kp.f, kp.f};
                for (int q = 0; q < 2; ++q) {
                    if (aa[q] == 0) continue;
                    // Hgg += w^2 a a^T (the pair terms of this row).
                    for (int r = 0; r < 2; ++r)
                        if (aa[r] != 0) S[size_t(kk[q]) * K + kk[r]] += w2 * aa[q] * aa[r];
                    rhs[kk[q]] += w2 * aa[q] * lnt[j];
                    idx.push_back(kk[q]);
                    coef.push_back(-w2 * aa[q]);  // Hge entry of this sample
                }
                hee += w2;
                rhs_e -= w2 * lnt[j];
                data_mass += w2;
            }
            // Schur update: S -= c c^T / hee, rhs -= c rhs_e / hee.
            const size_t m = idx.size();
            for (size_t a = 0; a < m; ++a) {
                rhs[idx[a]] -= coef[a] * rhs_e / hee;
                for (size_t b = 0; b < m; ++b)
                    S[size_t(idx[a]) * K + idx[b]] -= coef[a] * coef[b] / hee;
            }
        }
        if (used < 2)
            throw Error("response recovery: channel " + std::to_string(c) + " has " +
                        std::to_string(used) +
                        " pixel location(s) trusted in two or more exposures; the stack needs "
                        "overlapping exposures (or use --linear for linear data)");
        // Smoothness rows sqrt(lambda') h(z_k) (g[k-1] - 2 g[k] + g[k+1]), h the hat over the
        // whole code range (Debevec's weighting), so the untrusted end codes are extrapolated.
        // The second difference is g'' times the knot spacing squared, so it is rescaled to
        // the spacing of 256 knots (1/255 of the code range): ((K - 1) / 255)^2 on the
        // difference, its 4th power on lambda. The curvature then costs the same at any K
        // (unscaled, the prior's weight went as K^-4: on the synthetic bracket max
        // |g - g_true| was 0.44 at 64 knots and 0.069 at 1024 against 0.011 at 256).
        constexpr double kRefIntervals = 255;
        const double per_ref = double(K - 1) / kRefIntervals;
        double hat_mass = 0;
        std::vector<double> hat(K);
        for (int k = 0; k < K; ++k) {
            const double u = double(k) / (K - 1);
            hat[k] = 2 * std::min(u, 1 - u);
            if (k > 0 && k < K - 1) hat_mass += hat[k] * hat[k];
        }
        const double lambda =
            opt.smoothness * data_mass / hat_mass * (per_ref * per_ref) * (per_ref * per_ref);
        for (int k = 1; k < K - 1; ++k) {
            const double s = lambda * hat[k] * hat[k];
            const int kk[3] = {k - 1, k, k + 1};
            const double d[3] = {1, -2, 1};
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) S[size_t(kk[a]) * K + kk[b]] += s * d[a] * d[b];
        }
        // g[mid] = 0: drop its row and column.
        for (int k = 0; k < K; ++k) S[size_t(mid) * K + k] = S[size_t(k) * K + mid] = 0;
        S[size_t(mid) * K + mid] = 1;
        rhs[mid] = 0;
        if (!cholesky(S, K))
            throw Error("response recovery: the least squares for channel " + std::to_string(c) +
                        " is singular (the stack's codes do not determine a curve; try a larger "
                        "--smoothness or --linear)");
        cholesky_solve(S, K, rhs);
        std::copy(rhs.begin(), rhs.end(), curve.g.begin() + size_t(c) * K);
        curve.samples += used;

        // Weighted rms residual of the data rows, e_i at its optimum.
        double r2 = 0, m2 = 0;
        for (size_t p : samples) {
            double num = 0, den = 0;
            int trusted = 0;
            for (int j = 0; j < J; ++j) {
                const int z = stack[j]->codes[p * e0.nchannels + c];
                if (w[z] > 0)
                    ++trusted, num += w[z] * w[z] * (curve.eval(c, z) - lnt[j]), den += w[z] * w[z];
            }
            if (trusted < 2) continue;
            const double e = num / den;
            for (int j = 0; j < J; ++j) {
                const int z = stack[j]->codes[p * e0.nchannels + c];
                if (w[z] <= 0) continue;
                const double r = curve.eval(c, z) - lnt[j] - e;
                r2 += w[z] * w[z] * r * r;
                m2 += w[z] * w[z];
            }
        }
        curve.rms_residual[c] = m2 > 0 ? std::sqrt(r2 / m2) : 0;
    }
    curve.samples /= size_t(e0.nchannels);
    return curve;
}

void write_response_csv(const std::string& filename, const ResponseCurve& curve) {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(filename.c_str(), "w"),
                                                      std::fclose);
    if (!f) throw Error("cannot write response curve '" + filename + "'");
    std::fprintf(f.get(), "code");
    for (int c = 0; c < curve.nchannels; ++c) std::fprintf(f.get(), ",g_%d", c);
    std::fprintf(f.get(), "\n");
    const int rows = curve.linear ? 256 : curve.knots;
    for (int k = 0; k < rows; ++k) {
        const double code = double(k) * curve.max_code / (rows - 1);
        std::fprintf(f.get(), "%.2f", code);
        for (int c = 0; c < curve.nchannels; ++c) {
            const double g = curve.eval(c, code);
            if (std::isfinite(g))
                std::fprintf(f.get(), ",%.6f", g);
            else
                std::fprintf(f.get(), ",-inf");
        }
        std::fprintf(f.get(), "\n");
    }
    if (std::fflush(f.get()) != 0) throw Error("cannot write response curve '" + filename + "'");
}

ResponseCurve read_response_csv(const std::string& filename) {
    std::ifstream f(filename);
    if (!f) throw Error("cannot read response curve '" + filename + "'");
    auto fail = [&](int line, const std::string& why) {
        return Error("response curve '" + filename + "' line " + std::to_string(line) + ": " + why);
    };
    std::string line;
    if (!std::getline(f, line) || line.rfind("code,", 0) != 0)
        throw fail(1, "expected the header 'code,g_0,...'");
    const int nc = int(std::count(line.begin(), line.end(), ','));
    if (nc < 1 || nc > 4) throw fail(1, "expected 1 to 4 channels, got " + std::to_string(nc));
    std::vector<double> codes;
    std::vector<std::vector<double>> g(nc);
    for (int ln = 2; std::getline(f, line); ++ln) {
        if (line.empty()) continue;
        std::stringstream ss(line);
        std::string cell;
        std::vector<double> v;
        while (std::getline(ss, cell, ',')) {
            if (cell == "-inf") {
                v.push_back(-HUGE_VAL);
                continue;
            }
            size_t pos = 0;
            double x = 0;
            try {
                x = std::stod(cell, &pos);
            } catch (...) {
                pos = 0;
            }
            if (pos != cell.size() || cell.empty() || !std::isfinite(x))
                throw fail(ln, "'" + cell + "' is not a number");
            v.push_back(x);
        }
        if (int(v.size()) != nc + 1)
            throw fail(ln,
                       std::to_string(v.size()) + " values, expected " + std::to_string(nc + 1));
        codes.push_back(v[0]);
        for (int c = 0; c < nc; ++c) g[c].push_back(v[c + 1]);
    }
    const int K = int(codes.size());
    if (K < 16 || K > 4096) throw fail(K + 1, std::to_string(K) + " rows, expected 16 to 4096");
    const double max_code = codes.back();
    if (max_code != 255 && max_code != 65535)
        throw fail(K + 1,
                   "the last code is " + std::to_string(max_code) + ", expected 255 or 65535");
    for (int k = 0; k < K; ++k)
        if (std::abs(codes[k] - double(k) * max_code / (K - 1)) > 0.01)
            throw fail(k + 2,
                       "codes must be evenly spaced from 0 to " + std::to_string(int(max_code)));
    ResponseCurve curve;
    curve.nchannels = nc;
    curve.knots = K;
    curve.max_code = int(max_code);
    curve.rms_residual.assign(nc, 0.0);
    for (int c = 0; c < nc; ++c) {
        for (int k = 1; k < K; ++k)
            if (!std::isfinite(g[c][k])) throw fail(k + 2, "only code 0 may be -inf");
        curve.g.insert(curve.g.end(), g[c].begin(), g[c].end());
    }
    return curve;
}

}  // namespace batchtex
