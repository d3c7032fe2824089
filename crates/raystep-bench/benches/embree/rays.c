/* Traces a fixed set of rays with Embree 3's single-ray API, on one thread, for `raystep bench`.
 *
 * raystep writes the mesh and the rays it traces itself (the terrain's primary rays, and a
 * shadow ray toward each point light from every primary hit the light faces), so both programs
 * answer the same queries: closest hits for the primary rays (rtcIntersect1), any hits for the
 * shadow rays (rtcOccluded1). Embree works in float; the mesh and rays are rounded to float here.
 *
 *   mesh.bin: u64 vertex count, u64 triangle count, float xyz per vertex, u32 abc per triangle
 *   rays.bin: u64 primary count, u64 shadow count, then per ray float ox oy oz tnear dx dy dz tfar
 *
 * Prints one line: build seconds, best-of-N CPU seconds of the primary and the shadow rays, the
 * number of primary hits and of blocked shadow rays (to compare with raystep's).
 *
 *   cc -O2 rays.c -lembree3 -o rays && ./rays mesh.bin rays.bin [runs]
 */
#include <embree3/rtcore.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double cpu_seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "rays: cannot open %s\n", path);
        exit(2);
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    void *buf = malloc(n > 0 ? (size_t)n : 1);
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "rays: cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    *len = (size_t)n;
    return buf;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: rays mesh.bin rays.bin [runs]\n");
        return 2;
    }
    int runs = argc > 3 ? atoi(argv[3]) : 3;
    size_t mlen, rlen;
    uint64_t *mesh = read_file(argv[1], &mlen);
    uint64_t *rays = read_file(argv[2], &rlen);
    uint64_t nv = mesh[0], nt = mesh[1];
    uint64_t np = rays[0], ns = rays[1];
    if (mlen != 16 + nv * 12 + nt * 12 || rlen != 16 + (np + ns) * 32) {
        fprintf(stderr, "rays: inconsistent input sizes\n");
        return 2;
    }
    const float *verts = (const float *)(mesh + 2);
    const uint32_t *tris = (const uint32_t *)(verts + 3 * nv);
    const float *ray = (const float *)(rays + 2);

    RTCDevice device = rtcNewDevice("threads=1");
    if (!device) {
        fprintf(stderr, "rays: rtcNewDevice failed\n");
        return 2;
    }
    double b0 = cpu_seconds();
    RTCScene scene = rtcNewScene(device);
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *vb = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                        3 * sizeof(float), nv);
    uint32_t *ib = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                           3 * sizeof(uint32_t), nt);
    for (uint64_t i = 0; i < 3 * nv; i++) vb[i] = verts[i];
    for (uint64_t i = 0; i < 3 * nt; i++) ib[i] = tris[i];
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    double build = cpu_seconds() - b0;

    double best_p = INFINITY, best_s = INFINITY;
    uint64_t hits = 0, blocked = 0;
    for (int run = 0; run < runs; run++) {
        struct RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        hits = 0;
        double t0 = cpu_seconds();
        for (uint64_t i = 0; i < np; i++) {
            const float *r = ray + 8 * i;
            struct RTCRayHit rh;
            rh.ray.org_x = r[0];
            rh.ray.org_y = r[1];
            rh.ray.org_z = r[2];
            rh.ray.tnear = r[3];
            rh.ray.dir_x = r[4];
            rh.ray.dir_y = r[5];
            rh.ray.dir_z = r[6];
            rh.ray.tfar = r[7];
            rh.ray.time = 0.0f;
            rh.ray.mask = 0xFFFFFFFFu;
            rh.ray.id = 0;
            rh.ray.flags = 0;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(scene, &ctx, &rh);
            hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
        double t1 = cpu_seconds();
        blocked = 0;
        for (uint64_t i = np; i < np + ns; i++) {
            const float *r = ray + 8 * i;
            struct RTCRay rr;
            rr.org_x = r[0];
            rr.org_y = r[1];
            rr.org_z = r[2];
            rr.tnear = r[3];
            rr.dir_x = r[4];
            rr.dir_y = r[5];
            rr.dir_z = r[6];
            rr.tfar = r[7];
            rr.time = 0.0f;
            rr.mask = 0xFFFFFFFFu;
            rr.id = 0;
            rr.flags = 0;
            rtcOccluded1(scene, &ctx, &rr);
            blocked += rr.tfar < 0.0f;
        }
        double t2 = cpu_seconds();
        if (t1 - t0 < best_p) best_p = t1 - t0;
        if (t2 - t1 < best_s) best_s = t2 - t1;
    }
    printf("build %.6f primary %.6f shadow %.6f hits %llu blocked %llu\n", build, best_p, best_s,
           (unsigned long long)hits, (unsigned long long)blocked);
    rtcReleaseScene(scene);
    rtcReleaseDevice(device);
    return 0;
}
