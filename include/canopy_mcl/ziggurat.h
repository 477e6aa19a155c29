// Standard normal draws by Marsaglia and Tsang's ziggurat (J. Stat. Softw. 5(8), 2000), 128
// layers. The motion model draws three normals per particle and update: with 20000 particles
// std::normal_distribution (the polar method: a log, a square root and a rejection loop) is a
// large share of a filter update; the ziggurat's common case is one 64-bit draw, a compare and a
// multiply. The layer index and the value take separate bits of the draw (Doornik's remedy for
// the original's correlation between them).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace canopy_mcl {

class StandardNormal {
 public:
  template <class Rng>
  double operator()(Rng& rng) const {
    static_assert(Rng::max() - Rng::min() == UINT64_MAX, "needs a 64-bit generator");
    for (;;) {
      const uint64_t u = rng();
      const int layer = static_cast<int>(u & 127);
      const int32_t h = static_cast<int32_t>(u >> 32);  // signed: the sign of the draw
      const Tables& t = tables();
      const double x = h * t.w[layer];
      if (static_cast<uint32_t>(std::abs(static_cast<int64_t>(h))) < t.k[layer]) return x;
      if (layer == 0) {  // the tail beyond r, by Marsaglia's exponential method
        double a, b;
        do {
          a = -std::log(uniform(rng)) / kR;
          b = -std::log(uniform(rng));
        } while (b + b < a * a);
        return h > 0 ? kR + a : -kR - a;
      }
      if (t.f[layer] + uniform(rng) * (t.f[layer - 1] - t.f[layer]) < std::exp(-0.5 * x * x)) return x;
    }
  }

 private:
  static constexpr double kR = 3.442619855899;          // the base layer's right edge
  static constexpr double kArea = 9.91256303526217e-3;  // the area of each layer

  struct Tables {
    uint32_t k[128];
    double w[128], f[128];
    Tables() {
      const double m = 2147483648.0;  // 2^31
      double d = kR, t = kR;
      const double q = kArea / std::exp(-0.5 * d * d);
      k[0] = static_cast<uint32_t>((d / q) * m);
      k[1] = 0;
      w[0] = q / m;
      w[127] = d / m;
      f[0] = 1.0;
      f[127] = std::exp(-0.5 * d * d);
      for (int i = 126; i >= 1; --i) {
        d = std::sqrt(-2.0 * std::log(kArea / d + std::exp(-0.5 * d * d)));
        k[i + 1] = static_cast<uint32_t>((d / t) * m);
        t = d;
        f[i] = std::exp(-0.5 * d * d);
        w[i] = d / m;
      }
    }
  };
  static const Tables& tables() {
    static const Tables t;
    return t;
  }
  template <class Rng>
  static double uniform(Rng& rng) {  // in (0, 1)
    return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
};

}  // namespace canopy_mcl
