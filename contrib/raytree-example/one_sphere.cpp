// A Whitted tracer of one scene, one_sphere.ray, written the way the course's skeleton is laid
// out (traceRay, shade, shadowAttenuation), with the raytree.h lines a student adds marked
// "raytree:". It writes the ray tree of one pixel; CI compares it with raystep's:
//
//     g++ -std=c++11 -I contrib -o one_sphere contrib/raytree-example/one_sphere.cpp
//     ./one_sphere 12 7 20 mine.json
//     raystep tree contrib/raytree-example/one_sphere.ray --pixel 12,7 -w 20 --format json > raystep.json
//     raystep tree-diff raystep.json mine.json
//
// Arguments: X Y (PNG coordinates), WIDTH, the output file.

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "raytree.h"

struct Vec3 {
    double v[3];
    Vec3(double x = 0, double y = 0, double z = 0) { v[0] = x; v[1] = y; v[2] = z; }
    double operator[](int i) const { return v[i]; }
};
static Vec3 operator+(Vec3 a, Vec3 b) { return Vec3(a[0] + b[0], a[1] + b[1], a[2] + b[2]); }
static Vec3 operator-(Vec3 a, Vec3 b) { return Vec3(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }
static Vec3 operator*(double s, Vec3 a) { return Vec3(s * a[0], s * a[1], s * a[2]); }
static Vec3 prod(Vec3 a, Vec3 b) { return Vec3(a[0] * b[0], a[1] * b[1], a[2] * b[2]); }
static double dot(Vec3 a, Vec3 b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static Vec3 normalize(Vec3 a) { return (1.0 / std::sqrt(dot(a, a))) * a; }

// one_sphere.ray
static const Vec3 EYE(0, 0, 4), AMBIENT_LIGHT(0.2, 0.2, 0.2);
static const Vec3 LIGHT_POS(3, 3, 5), LIGHT_COLOR(1, 0.9, 0.8);
static const Vec3 KA(0.1, 0.1, 0.1), KD(0.7, 0.2, 0.1), KS(0.5, 0.5, 0.5), KR(0.3, 0.3, 0.3);
static const double SHININESS = 32, RAY_EPSILON = 1e-5;
static const int MAX_DEPTH = 3;

// The unit sphere at the origin: the nearest t > tmin, or -1.
static double intersect(Vec3 p, Vec3 d, double tmin) {
    double b = dot(p, d), c = dot(p, p) - 1, disc = b * b - c;
    if (disc < 0) return -1;
    double s = std::sqrt(disc);
    if (-b - s > tmin) return -b - s;
    if (-b + s > tmin) return -b + s;
    return -1;
}

static Vec3 shadowAttenuation(Vec3 q, Vec3 l) {
    raytree::Ray rt(q, l);                           // raytree: the shadow ray
    double t = intersect(q, l, RAY_EPSILON);
    double to_light = std::sqrt(dot(LIGHT_POS - q, LIGHT_POS - q));
    Vec3 atten = (t > 0 && t < to_light) ? Vec3(0, 0, 0) : Vec3(1, 1, 1);
    return raytree::returned(atten);                 // raytree: its attenuation
}

static Vec3 shade(Vec3 q, Vec3 n, Vec3 d) {
    Vec3 i = prod(KA, AMBIENT_LIGHT);
    Vec3 l = normalize(LIGHT_POS - q);               // light 1, the only one
    double n_dot_l = dot(n, l);
    if (n_dot_l > 0) {
        raytree::next(raytree::SHADOW, 1);           // raytree: the next ray is light 1's
        Vec3 shadow = shadowAttenuation(q, l);
        Vec3 h = normalize(l - d);
        double spec = std::pow(std::fmax(dot(n, h), 0.0), SHININESS);
        Vec3 term = n_dot_l * KD + spec * KS;
        i = i + prod(prod(shadow, LIGHT_COLOR), term);   // distance attenuation is 1 here
    }
    return i;
}

static Vec3 traceRay(Vec3 p, Vec3 d, int depth) {
    raytree::Ray rt(p, d);                           // raytree: this ray
    double t = intersect(p, d, RAY_EPSILON);
    if (t < 0) return raytree::returned(Vec3(0, 0, 0));  // raytree: a miss returns black
    Vec3 q = p + t * d;
    Vec3 n = normalize(q);                           // outward; the ray comes from outside
    raytree::hit(t, q, n);                           // raytree: the hit
    Vec3 i = shade(q, n, d);
    if (depth < MAX_DEPTH) {
        Vec3 r = d - (2 * dot(d, n)) * n;
        raytree::next(raytree::REFLECTED);           // raytree: the next ray is reflected
        i = i + prod(KR, traceRay(q, r, depth + 1));
    }
    return raytree::returned(i);                     // raytree: this ray's colour
}

int main(int argc, char** argv) {
    int x = argc > 1 ? std::atoi(argv[1]) : 12;
    int y = argc > 2 ? std::atoi(argv[2]) : 7;
    int w = argc > 3 ? std::atoi(argv[3]) : 20;
    const char* out = argc > 4 ? argv[4] : "mine.json";
    int h = w;                                       // aspect ratio 1
    int j = h - 1 - y;                               // the course counts rows from the bottom
    // The course's camera: the pixel's lower-left corner, image plane at distance 1, height 1.
    Vec3 dir = normalize(Vec3(double(x) / w - 0.5, double(j) / h - 0.5, -1));
    raytree::start(x, y);                            // raytree: record this pixel
    Vec3 c = traceRay(EYE, dir, 0);
    if (!raytree::finish(out)) return 1;             // raytree: write the tree
    std::printf("pixel %d,%d: %g %g %g\n", x, y, c[0], c[1], c[2]);
    return 0;
}
