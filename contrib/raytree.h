// raytree.h: record the ray tree of one pixel in your Whitted ray tracer and write it as
// raystep's ray-tree JSON (schema "raystep-raytree/1", the student subset described in raystep's
// docs/raytree-student.md), to compare with raystep's own tree:
//
//     raystep tree scene.ray --pixel X,Y -w W --format json > raystep.json
//     raystep tree-diff raystep.json mine.json
//
// One header, C++11, nothing but the standard library. Recording is off until start() is called,
// and then only on the thread that called it, so a multi-threaded render is unaffected; every
// call costs one test of a flag while it is off.
//
// What to add (the lines for the course's skeleton are in docs/raytree-student.md):
//
//     raytree::start(x, y);                 // before tracing the pixel (PNG coordinates)
//     ... trace the pixel's primary ray ...
//     raytree::finish("mine.json");          // after it: writes the file, recording stops
//
//   at the top of the function that traces a ray and returns its colour (also the one that
//   traces a shadow ray and returns its attenuation):
//     raytree::Ray rt(origin, direction);   // the node ends when `rt` goes out of scope
//   where that ray's closest hit is known (not for shadow rays):
//     raytree::hit(t, point, normal);       // the normal your shading uses, facing the ray
//   where it returns:
//     return raytree::returned(colour);
//   just before tracing a secondary ray:
//     raytree::next(raytree::REFLECTED);    // or raytree::REFRACTED
//     raytree::next(raytree::SHADOW, j);    // the shadow ray toward light j (1, 2, ... in file order)
//
// Vectors may be of any type with v[0], v[1], v[2] (the skeleton's Vec3d, double[3], ...).
// Node ids follow raystep's: the primary ray is 0, its shadow ray toward light j is 0.Lj, its
// reflected ray 0.R, its refracted ray 0.T, then 0.T.R, 0.T.T.L1, and so on.

#ifndef RAYSTEP_RAYTREE_H
#define RAYSTEP_RAYTREE_H

#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

namespace raytree {

enum Kind { PRIMARY, SHADOW, REFLECTED, REFRACTED };

// The most rays recorded for one pixel (raystep's own limit): past it, rays are not recorded
// and finish() reports the tree as cut.
const std::size_t MAX_NODES = 20000;

namespace detail {

struct Node {
    std::string id;
    Kind kind;
    int light;
    double origin[3], direction[3];
    bool has_hit;
    double t, point[3], normal[3];
    bool has_color;
    double color[3];
    std::vector<std::size_t> children;
};

struct State {
    bool on;
    int x, y;
    std::vector<Node> nodes;
    std::vector<std::size_t> stack;  // the rays being traced, innermost last
    bool pending;                    // next() was called for the next ray
    Kind next_kind;
    int next_light;
    bool cut;                        // more than MAX_NODES rays
    State() : on(false), x(0), y(0), pending(false), next_kind(PRIMARY), next_light(0), cut(false) {}
};

inline State& state() {
    static thread_local State s;
    return s;
}

template <class V>
inline void copy3(double out[3], const V& v) {
    out[0] = static_cast<double>(v[0]);
    out[1] = static_cast<double>(v[1]);
    out[2] = static_cast<double>(v[2]);
}

inline void number(std::FILE* f, double x) {
    if (std::isfinite(x)) {
        std::fprintf(f, "%.17g", x);
    } else {
        std::fputs("null", f);  // JSON has no NaN or infinity; raystep writes null too
    }
}

inline void vec3(std::FILE* f, const double v[3]) {
    std::fputc('[', f);
    for (int i = 0; i < 3; ++i) {
        if (i) std::fputc(',', f);
        number(f, v[i]);
    }
    std::fputc(']', f);
}

inline const char* kind_name(Kind k) {
    switch (k) {
        case PRIMARY: return "primary";
        case SHADOW: return "shadow";
        case REFLECTED: return "reflected";
        case REFRACTED: return "refracted";
    }
    return "primary";
}

inline void write_node(std::FILE* f, const State& s, std::size_t i, int indent) {
    const Node& n = s.nodes[i];
    std::string pad(static_cast<std::size_t>(indent), ' ');
    std::fprintf(f, "{\"id\": \"%s\", \"kind\": \"%s\"", n.id.c_str(), kind_name(n.kind));
    if (n.kind == SHADOW) std::fprintf(f, ", \"light\": %d", n.light);
    std::fputs(",\n", f);
    std::fprintf(f, "%s  \"origin\": ", pad.c_str());
    vec3(f, n.origin);
    std::fputs(", \"direction\": ", f);
    vec3(f, n.direction);
    if (n.has_hit) {
        std::fprintf(f, ",\n%s  \"hit\": {\"t\": ", pad.c_str());
        number(f, n.t);
        std::fputs(", \"point\": ", f);
        vec3(f, n.point);
        std::fputs(", \"shading_normal\": ", f);
        vec3(f, n.normal);
        std::fputc('}', f);
    }
    if (n.has_color) {
        std::fprintf(f, ",\n%s  \"color\": ", pad.c_str());
        vec3(f, n.color);
    }
    std::fprintf(f, ",\n%s  \"children\": [", pad.c_str());
    for (std::size_t c = 0; c < n.children.size(); ++c) {
        std::fprintf(f, "%s\n%s    ", c ? "," : "", pad.c_str());
        write_node(f, s, n.children[c], indent + 4);
    }
    if (!n.children.empty()) std::fprintf(f, "\n%s  ", pad.c_str());
    std::fputs("]}", f);
}

}  // namespace detail

// Starts recording the tree of PNG pixel (x, y): x to the right, y down from the top row. If your
// loop uses the course's (i, j), with j counted from the bottom row, pass (i, height - 1 - j).
inline void start(int x, int y) {
    detail::State& s = detail::state();
    s = detail::State();
    s.on = true;
    s.x = x;
    s.y = y;
}

// True while a tree is being recorded on this thread.
inline bool recording() { return detail::state().on; }

// Says what the next ray traced is: REFLECTED, REFRACTED, or SHADOW toward light j (1-based, the
// lights in scene-file order). The primary ray needs no call.
inline void next(Kind kind, int light = 0) {
    detail::State& s = detail::state();
    if (!s.on) return;
    s.pending = true;
    s.next_kind = kind;
    s.next_light = light;
}

// One ray of the tree, from its construction to the end of its scope.
class Ray {
public:
    template <class V>
    Ray(const V& origin, const V& direction) : active_(false) {
        detail::State& s = detail::state();
        if (!s.on) return;
        if (s.nodes.size() >= MAX_NODES) {
            s.cut = true;
            s.pending = false;
            return;
        }
        detail::Node n;
        n.kind = PRIMARY;
        n.light = 0;
        if (s.stack.empty()) {
            n.id = "0";
        } else {
            const std::string& parent = s.nodes[s.stack.back()].id;
            if (!s.pending) {
                // A secondary ray without next(): the id says so, and tree-diff will show it.
                n.id = parent + ".?";
            } else {
                n.kind = s.next_kind;
                n.light = s.next_light;
                switch (s.next_kind) {
                    case SHADOW: n.id = parent + ".L" + std::to_string(s.next_light); break;
                    case REFLECTED: n.id = parent + ".R"; break;
                    case REFRACTED: n.id = parent + ".T"; break;
                    case PRIMARY: n.id = parent + ".P"; break;
                }
            }
        }
        s.pending = false;
        detail::copy3(n.origin, origin);
        detail::copy3(n.direction, direction);
        n.has_hit = false;
        n.t = 0;
        n.has_color = false;
        std::size_t index = s.nodes.size();
        if (!s.stack.empty()) s.nodes[s.stack.back()].children.push_back(index);
        s.nodes.push_back(n);
        s.stack.push_back(index);
        active_ = true;
    }
    ~Ray() {
        if (active_) {
            detail::State& s = detail::state();
            if (!s.stack.empty()) s.stack.pop_back();
        }
    }

private:
    Ray(const Ray&);
    Ray& operator=(const Ray&);
    bool active_;
};

// The closest hit of the current ray: its distance t along the ray, the point, and the normal the
// shading uses, facing the ray (flipped when the ray leaves an object). Ignored for shadow rays,
// whose surfaces crossed raystep records differently.
template <class V, class W>
inline void hit(double t, const V& point, const W& normal) {
    detail::State& s = detail::state();
    if (!s.on || s.stack.empty()) return;
    detail::Node& n = s.nodes[s.stack.back()];
    if (n.kind == SHADOW) return;
    n.has_hit = true;
    n.t = t;
    detail::copy3(n.point, point);
    detail::copy3(n.normal, normal);
}

// Records the colour the current ray returns (a shadow ray: its attenuation) and gives it back:
// `return raytree::returned(colour);`.
template <class V>
inline const V& returned(const V& colour) {
    detail::State& s = detail::state();
    if (s.on && !s.stack.empty()) {
        detail::Node& n = s.nodes[s.stack.back()];
        n.has_color = true;
        detail::copy3(n.color, colour);
    }
    return colour;
}

// Writes the recorded tree to `path` and stops recording. False (with a message on stderr) when
// the file cannot be written or nothing was recorded; a tree cut at MAX_NODES is written and
// reported.
inline bool finish(const char* path) {
    detail::State& s = detail::state();
    s.on = false;
    if (s.nodes.empty()) {
        std::fprintf(stderr, "raytree: no ray was recorded (is raytree::Ray in your traceRay?)\n");
        return false;
    }
    std::FILE* f = std::fopen(path, "w");
    if (!f) {
        std::perror(path);
        return false;
    }
    std::fprintf(f, "{\"schema\": \"raystep-raytree/1\", \"pixel\": [%d, %d],\n \"root\": ", s.x, s.y);
    detail::write_node(f, s, 0, 1);
    std::fputs("}\n", f);
    bool ok = std::ferror(f) == 0;
    ok = std::fclose(f) == 0 && ok;
    if (!ok) std::fprintf(stderr, "raytree: cannot write %s\n", path);
    if (s.cut) {
        std::fprintf(stderr, "raytree: more than %lu rays; the tree in %s is cut\n",
                     static_cast<unsigned long>(MAX_NODES), path);
    }
    return ok;
}

}  // namespace raytree

#endif  // RAYSTEP_RAYTREE_H
