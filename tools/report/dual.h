// Forward-mode dual numbers in two variables (the image x and y): a geometry written once
// as a template gives its exact mapping in double and its exact derivatives in Dual2.
#pragma once

#include <cmath>

namespace batchtex::scene {

struct Dual2 {
    double v = 0, dx = 0, dy = 0;
    Dual2() = default;
    Dual2(double value) : v(value) {}  // NOLINT: constants promote implicitly
    Dual2(double value, double ddx, double ddy) : v(value), dx(ddx), dy(ddy) {}
};

inline Dual2 operator+(Dual2 a, Dual2 b) {
    return {a.v + b.v, a.dx + b.dx, a.dy + b.dy};
}
inline Dual2 operator-(Dual2 a, Dual2 b) {
    return {a.v - b.v, a.dx - b.dx, a.dy - b.dy};
}
inline Dual2 operator-(Dual2 a) {
    return {-a.v, -a.dx, -a.dy};
}
inline Dual2 operator*(Dual2 a, Dual2 b) {
    return {a.v * b.v, a.dx * b.v + a.v * b.dx, a.dy * b.v + a.v * b.dy};
}
inline Dual2 operator/(Dual2 a, Dual2 b) {
    const double q = a.v / b.v;
    return {q, (a.dx - q * b.dx) / b.v, (a.dy - q * b.dy) / b.v};
}
inline bool operator<(Dual2 a, Dual2 b) {
    return a.v < b.v;
}
inline bool operator>(Dual2 a, Dual2 b) {
    return a.v > b.v;
}
inline Dual2 sqrt(Dual2 a) {
    const double r = std::sqrt(a.v);
    return {r, a.dx / (2 * r), a.dy / (2 * r)};
}
inline Dual2 atan2(Dual2 y, Dual2 x) {
    const double r2 = x.v * x.v + y.v * y.v;
    return {std::atan2(y.v, x.v), (x.v * y.dx - y.v * x.dx) / r2, (x.v * y.dy - y.v * x.dy) / r2};
}

inline double value(double a) {
    return a;
}
inline double value(const Dual2& a) {
    return a.v;
}
using std::atan2;
using std::sqrt;

template <class T>
struct Vec3 {
    T x, y, z;
};
template <class T>
Vec3<T> operator+(const Vec3<T>& a, const Vec3<T>& b) {
    return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
Vec3<T> operator-(const Vec3<T>& a, const Vec3<T>& b) {
    return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T, class S>
Vec3<T> operator*(const S& k, const Vec3<T>& a) {
    return {T(k) * a.x, T(k) * a.y, T(k) * a.z};
}
template <class T, class U>
auto dot(const Vec3<T>& a, const Vec3<U>& b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
Vec3<T> lift(const Vec3<double>& a) {
    return {T(a.x), T(a.y), T(a.z)};
}

}  // namespace batchtex::scene
