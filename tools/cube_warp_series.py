#!/usr/bin/env python3
"""The cube texel warp's series (src/base/cube_series.h): derives the inverse cdf of the
density exp(k1 v + k2 v^2 + k3 v^3 + k4 v^4), v = x - 1/2, as a series in the k, and
measures each order's error against the exact marginal inverse of a cube texel (the solid
angle of [a0, a] x [b0, b1], inverted by root finding at 30 digits), first with the
log-density's exact derivatives, then with the kernels' terms (cube_series::terms and
marginal_extra); and the kernels' third order for the conditional (exact: linear in
h(b) = b / sqrt(1 + a^2 + b^2)). Prints the table of docs/env-sampling.md (Cube warp).
Needs python3-sympy (and its mpmath).

    python3 tools/cube_warp_series.py
"""
import mpmath as mp
import sympy as sp

mp.mp.dps = 30
e, t, x, s = sp.symbols("e t x s")
K = sp.symbols("K1:5")
ORDER = 4


def inverse_series():
    v = s - sp.Rational(1, 2)
    density = sp.series(sp.exp(sum(e ** (m + 1) * K[m] * v ** (m + 1) for m in range(ORDER))),
                        e, 0, ORDER + 1).removeO()
    cdf = sp.integrate(sp.expand(density), (s, 0, t))
    cdf = sp.series(cdf / cdf.subs(t, 1), e, 0, ORDER + 1).removeO()
    T = sp.symbols("T1:%d" % (ORDER + 1))
    guess = x + sum(e ** (m + 1) * T[m] for m in range(ORDER))
    eq = sp.series(cdf.subs(t, guess) - x, e, 0, ORDER + 1).removeO()
    sol = {}
    for m in range(ORDER):
        coeff = sp.expand(eq.coeff(e, m + 1)).subs(sol)
        sol[T[m]] = sp.factor(sp.solve(coeff, T[m])[0])
        print("order %d term:" % (m + 1), sol[T[m]])
    return [sp.lambdify((x,) + K, sol[T[m]], "mpmath") for m in range(ORDER)]


def corner(a, b):
    return mp.atan(a * b / mp.sqrt(1 + a * a + b * b))


def marginal_inverse(u, a0, a1, b0, b1):
    g = lambda a: corner(a, b1) - corner(a, b0)
    target = g(a0) + u * (g(a1) - g(a0))
    return mp.findroot(lambda a: g(a) - target, a0 + u * (a1 - a0))


def main():
    terms = inverse_series()
    a, b0, b1 = sp.symbols("a b0 b1")
    h = lambda b: b / sp.sqrt(1 + a * a + b * b)
    log_m = sp.log((h(b1) - h(b0)) / (1 + a * a))
    exact = [sp.lambdify((a, b0, b1), sp.diff(log_m, a, m + 1), "mpmath") for m in range(ORDER)]

    def kernels_k(u, d, rho, extra):
        # cube_series::terms.
        z = u * u * rho
        l1 = -3 * u * rho + extra
        return [d * l1, d * d * (-1.5 * rho) * (1 - 2 * z), d ** 3 * u * rho ** 2 * (3 - 4 * z), 0]

    def conditional_inverse(u, a, b0, b1):
        c = 1 + a * a
        h0, h1 = b0 / mp.sqrt(c + b0 * b0), b1 / mp.sqrt(c + b1 * b1)
        h = h0 + u * (h1 - h0)
        return h * mp.sqrt(c) / mp.sqrt(1 - h * h)

    print("texels, then the worst error in face-plane units of the marginal's orders 1..4"
          " (exact derivatives), of its order 3 with the kernels' terms, and of the"
          " conditional's order 3 with the kernels' terms")
    for n in [16, 32, 64, 128, 296, 1024]:
        worst = [0] * (ORDER + 2)
        for i, j in [(0, 0), (n - 1, 0), (0, n // 2), (n // 3, n // 5), (n - 1, n - 1),
                     (n // 2, n // 2), (n // 2 - 1, n // 2)]:
            d = mp.mpf(2) / n
            a0, c0 = mp.mpf(2 * i - n) / n, mp.mpf(2 * j - n) / n
            am, bm = a0 + d / 2, c0 + d / 2
            k_exact = [d ** (m + 1) * exact[m](am, c0, c0 + d) / mp.factorial(m + 1)
                       for m in range(ORDER)]
            rho = 1 / (1 + am * am + bm * bm)
            k_kern = kernels_k(am, d, rho, d * d / 4 * am * rho ** 2 * (1 - 10 * bm * bm * rho))
            for q in range(1, 16):
                u = mp.mpf(q) / 16
                want = (marginal_inverse(u, a0, a0 + d, c0, c0 + d) - a0) / d
                got = u
                for m in range(ORDER):
                    got += terms[m](u, *k_exact)
                    worst[m] = max(worst[m], abs(got - want) * d)
                kern = u + sum(terms[m](u, *k_kern) for m in range(3))
                worst[ORDER] = max(worst[ORDER], abs(kern - want) * d)
                # The conditional at this point's a.
                a_here = a0 + want * d
                k_cond = kernels_k(bm, d, 1 / (1 + a_here * a_here + bm * bm), 0)
                for p in range(1, 16):
                    y = mp.mpf(p) / 16
                    exact_b = conditional_inverse(y, a_here, c0, c0 + d)
                    got_b = c0 + d * (y + sum(terms[m](y, *k_cond) for m in range(3)))
                    worst[ORDER + 1] = max(worst[ORDER + 1], abs(got_b - exact_b))
        print(n, " ".join("%.2g" % float(w) for w in worst))


if __name__ == "__main__":
    main()
