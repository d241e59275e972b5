/* Compiled grid transforms, each equal to scipy.ndimage's (which the daemon then need not import to start).
 *
 * Arrays come in through the buffer protocol (no numpy headers), row-major h x w; the work runs without the GIL.
 *
 * edt(grid, dist, rows, cols, s0, s1): the exact Euclidean distance transform (Felzenszwalb & Huttenlocher 2012,
 * "Distance Transforms of Sampled Functions": a 1-D pass down each column, then the lower envelope of the
 * parabolas along each row). grid is bool/uint8; for every cell the nearest cell where grid is 0 (a feature),
 * with cells s0 apart along a column and s1 along a row, is written to rows/cols (int32) and its distance to
 * dist (float64) as scipy's distance_transform_edt computes it from its feature transform:
 * sqrt(((fr - r) s0)^2 + ((fc - c) s1)^2). Of equally near features the one of the smallest column, then of the
 * smallest row is taken, as scipy's feature transform (Maurer et al. 2003) takes it. Without any feature every
 * cell gets the feature (-1, 0), as from scipy.
 *
 * label(grid, out, diagonal) -> n: the connected components of the non-zero cells (4-connected, or 8 with
 * diagonal), numbered 1..n in the raster order of their first cell as scipy's label numbers them; 0 elsewhere.
 *
 * dilate_rows(grid, out, size): out[i, j] = any of grid[i, j - size/2 .. j - size/2 + size - 1] (the cells
 * beyond the row count as 0): scipy's maximum_filter1d(grid, size, axis=1, mode="constant") of a 0/1 grid.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "_buffers.h"

/* Get count 2-D grids by get_arrays, all of the first one's shape; returns how many were got (count unless one
 * failed: the error is set), all to be released by release_arrays. */
static int get_grids(PyObject *const *objs, Py_buffer *views, int count, const char *const *names,
                     const char *const *formats, const Py_ssize_t *sizes, const int *writable)
{
    const int ndims[4] = {2, 2, 2, 2};
    int got = get_arrays(objs, views, count, names, formats, sizes, ndims, writable);
    for (int i = 1; i < got; i++)
        if (views[i].shape[0] != views[0].shape[0] || views[i].shape[1] != views[0].shape[1]) {
            PyErr_Format(PyExc_ValueError, "%s must have the shape of %s", names[i], names[0]);
            break;
        }
    if (got == count && !PyErr_Occurred() && views[0].shape[0] * views[0].shape[1] >= INT32_MAX)
        PyErr_Format(PyExc_ValueError, "%s has too many cells for 32-bit labels and indices", names[0]);
    return got;
}

/* Down each column, the nearest feature row of every cell (the upper one of two as near), -1 if none: a sweep down
 * keeps the last feature row of each column, a sweep up the next one. */
static void nearest_in_columns(const uint8_t *grid, Py_ssize_t h, Py_ssize_t w, int32_t *near)
{
    for (Py_ssize_t r = 0; r < h; r++)
        for (Py_ssize_t c = 0; c < w; c++)
            near[r * w + c] = grid[r * w + c] == 0 ? (int32_t)r : r > 0 ? near[(r - 1) * w + c] : -1;
    for (Py_ssize_t r = h - 2; r >= 0; r--)
        for (Py_ssize_t c = 0; c < w; c++) {
            int32_t below = near[(r + 1) * w + c], above = near[r * w + c];
            if (below > r && (above < 0 || below - r < r - above))
                near[r * w + c] = below;
        }
}

/* Along row r, the nearest of the column features `near` (near[c]: the feature row of column c, -1 none) for each
 * cell: the lower envelope of the parabolas g_c + ((p - c) s1)^2, g_c = ((near[c] - r) s0)^2, held as its sites
 * v[0..k]. A new parabola w hides the top one v (u before it) when w meets v before v meets u: F&H's comparison of
 * the two intersections, multiplied out as c g_v - b g_u - a g_w - a b c > 0 (a, b, c the offsets v - u, w - v, w - u
 * times s1), the arithmetic scipy's feature transform decides with, so that its rounding decides alike; a site
 * meeting both at one point stays (it never wins: of equal distances the earlier site is taken). */
static void envelope_row(const int32_t *near, Py_ssize_t w, Py_ssize_t r, double s0, double s1, Py_ssize_t *v,
                         double *g, int32_t *rows, int32_t *cols, double *dist)
{
    Py_ssize_t k = -1;
    for (Py_ssize_t q = 0; q < w; q++) {
        if (near[q] < 0)
            continue;
        double t = (double)(near[q] - r) * s0;
        g[q] = t * t;
        while (k >= 1) {
            Py_ssize_t u = v[k - 1], m = v[k];
            double a = (double)(m - u) * s1, b = (double)(q - m) * s1, c = a + b;
            if (c * g[m] - b * g[u] - a * g[q] - a * b * c <= 0.0)
                break;
            k--;
        }
        v[++k] = q;
    }
    Py_ssize_t j = 0;
    for (Py_ssize_t p = 0; p < w; p++) {
        double t0 = (double)(near[v[j]] - r) * s0, t1 = (double)(v[j] - p) * s1, best = t0 * t0 + t1 * t1;
        while (j < k) {
            t0 = (double)(near[v[j + 1]] - r) * s0;
            t1 = (double)(v[j + 1] - p) * s1;
            double next = t0 * t0 + t1 * t1;
            if (!(next < best))
                break;
            best = next;
            j++;
        }
        rows[p] = near[v[j]];
        cols[p] = (int32_t)v[j];
        dist[p] = sqrt(best);
    }
}

/* The distance transform of an h x w grid with at least one feature, rows/cols/dist as edt writes them. */
static int edt_run(const uint8_t *grid, Py_ssize_t h, Py_ssize_t w, double s0, double s1, int32_t *rows,
                   int32_t *cols, double *dist)
{
    int32_t *line = malloc((size_t)w * sizeof *line);
    Py_ssize_t *v = malloc((size_t)w * sizeof *v);
    double *g = malloc((size_t)w * sizeof *g);
    if (!line || !v || !g) {
        free(line);
        free(v);
        free(g);
        return -1;
    }
    nearest_in_columns(grid, h, w, rows);
    for (Py_ssize_t r = 0; r < h; r++) {
        memcpy(line, rows + r * w, (size_t)w * sizeof *line);
        envelope_row(line, w, r, s0, s1, v, g, rows + r * w, cols + r * w, dist + r * w);
    }
    free(line);
    free(v);
    free(g);
    return 0;
}

static PyObject *edt(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *objs[4];
    double s0, s1;
    if (!PyArg_ParseTuple(args, "OOOOdd:edt", &objs[0], &objs[1], &objs[2], &objs[3], &s0, &s1))
        return NULL;
    Py_buffer views[4];
    const char *const names[4] = {"grid", "dist", "rows", "cols"}, *const formats[4] = {"?B", "d", "il", "il"};
    const Py_ssize_t sizes[4] = {1, 8, 4, 4};
    const int writable[4] = {0, 1, 1, 1};
    int got = get_grids(objs, views, 4, names, formats, sizes, writable);
    if (got == 4 && !PyErr_Occurred()) {
        const uint8_t *grid = views[0].buf;
        Py_ssize_t h = views[0].shape[0], w = views[0].shape[1], n = h * w;
        int32_t *rows = views[2].buf, *cols = views[3].buf;
        double *dist = views[1].buf;
        Py_ssize_t i = 0;
        while (i < n && grid[i] != 0)
            i++;
        int failed = 0;
        Py_BEGIN_ALLOW_THREADS
        if (i < n)
            failed = edt_run(grid, h, w, s0, s1, rows, cols, dist);
        else
            for (Py_ssize_t r = 0; r < h; r++)
                for (Py_ssize_t c = 0; c < w; c++) {
                    double t0 = (double)(-1 - r) * s0, t1 = (double)(0 - c) * s1;
                    rows[r * w + c] = -1;
                    cols[r * w + c] = 0;
                    dist[r * w + c] = sqrt(t0 * t0 + t1 * t1);
                }
        Py_END_ALLOW_THREADS
        if (failed)
            PyErr_NoMemory();
    }
    release_arrays(views, got);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

/* The root of label a in the union-find forest `parent`, halving the path on the way. */
static int32_t find(int32_t *parent, int32_t a)
{
    while (parent[a] != a) {
        parent[a] = parent[parent[a]];
        a = parent[a];
    }
    return a;
}

/* Join the trees of a and b under the smaller root; returns it. */
static int32_t join(int32_t *parent, int32_t a, int32_t b)
{
    a = find(parent, a);
    b = find(parent, b);
    if (a < b) {
        parent[b] = a;
        return a;
    }
    parent[a] = b;
    return b;
}

/* Two raster passes: provisional labels, joined where cells touch (each tree's root its smallest label, the one of
 * the component's first cell, so numbering the roots in order numbers the components by their first cells), then
 * each cell's root's number. Of the neighbours scanned before a cell, left (a), up-left (d), up (b), up-right (e):
 * 8-connected, a, d and e all touch b and were joined with it when scanned, and d touches a, so only e with a or d
 * is ever joined. Returns n, or -1 if memory ran out. */
static Py_ssize_t label_run(const uint8_t *grid, Py_ssize_t h, Py_ssize_t w, int diagonal, int32_t *out)
{
    Py_ssize_t n = 0;
    int32_t *parent = malloc((size_t)(h * w + 1) * sizeof *parent);
    if (!parent)
        return -1;
    int32_t next = 1;
    parent[0] = 0;
    for (Py_ssize_t r = 0; r < h; r++)
        for (Py_ssize_t c = 0; c < w; c++) {
            Py_ssize_t i = r * w + c;
            if (grid[i] == 0) {
                out[i] = 0;
                continue;
            }
            int32_t a = c > 0 ? out[i - 1] : 0, b = r > 0 ? out[i - w] : 0, got;
            if (diagonal) {
                int32_t d = r > 0 && c > 0 ? out[i - w - 1] : 0, e = r > 0 && c + 1 < w ? out[i - w + 1] : 0;
                if (b)
                    got = b;
                else if (e)
                    got = a ? join(parent, e, a) : d ? join(parent, e, d) : e;
                else
                    got = a ? a : d;
            } else {
                got = a && b && a != b ? join(parent, a, b) : a ? a : b;
            }
            if (!got) {
                got = next++;
                parent[got] = got;
            }
            out[i] = got;
        }
    for (int32_t a = 1; a < next; a++) /* a parent is a smaller label, so already renumbered */
        parent[a] = parent[a] == a ? (int32_t)++n : parent[parent[a]];
    for (Py_ssize_t i = 0; i < h * w; i++)
        out[i] = parent[out[i]];
    free(parent);
    return n;
}

static PyObject *label(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *objs[2];
    int diagonal;
    if (!PyArg_ParseTuple(args, "OOp:label", &objs[0], &objs[1], &diagonal))
        return NULL;
    Py_buffer views[2];
    const char *const names[2] = {"grid", "out"}, *const formats[2] = {"?B", "il"};
    const Py_ssize_t sizes[2] = {1, 4};
    const int writable[2] = {0, 1};
    Py_ssize_t n = 0;
    int got = get_grids(objs, views, 2, names, formats, sizes, writable);
    if (got == 2 && !PyErr_Occurred()) {
        Py_BEGIN_ALLOW_THREADS
        n = label_run(views[0].buf, views[0].shape[0], views[0].shape[1], diagonal, views[1].buf);
        Py_END_ALLOW_THREADS
        if (n < 0)
            PyErr_NoMemory();
    }
    release_arrays(views, got);
    if (PyErr_Occurred())
        return NULL;
    return PyLong_FromSsize_t(n);
}

static PyObject *dilate_rows(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *objs[2];
    Py_ssize_t size;
    if (!PyArg_ParseTuple(args, "OOn:dilate_rows", &objs[0], &objs[1], &size))
        return NULL;
    if (size < 1) {
        PyErr_SetString(PyExc_ValueError, "size must be at least 1");
        return NULL;
    }
    Py_buffer views[2];
    const char *const names[2] = {"grid", "out"}, *const formats[2] = {"?B", "?B"};
    const Py_ssize_t sizes[2] = {1, 1};
    const int writable[2] = {0, 1};
    int got = get_grids(objs, views, 2, names, formats, sizes, writable);
    if (got == 2 && !PyErr_Occurred()) {
        const uint8_t *grid = views[0].buf;
        uint8_t *out = views[1].buf;
        Py_ssize_t h = views[0].shape[0], w = views[0].shape[1], before = size / 2, after = size - 1 - before;
        if (before > w)
            before = w; /* a window wider than the row reaches every cell of it either way */
        if (after > w)
            after = w;
        Py_BEGIN_ALLOW_THREADS
        for (Py_ssize_t r = 0; r < h; r++) {
            const uint8_t *in = grid + r * w;
            Py_ssize_t last = -1 - before - after; /* the last set column seen, up to after ahead */
            for (Py_ssize_t c = 0; c < w + after; c++) {
                if (c < w && in[c])
                    last = c;
                if (c >= after)
                    out[r * w + c - after] = last >= c - after - before;
            }
        }
        Py_END_ALLOW_THREADS
    }
    release_arrays(views, got);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"edt", edt, METH_VARARGS, "edt(grid, dist, rows, cols, s0, s1): exact Euclidean distances and features"},
    {"label", label, METH_VARARGS, "label(grid, out, diagonal) -> n: connected components numbered in raster order"},
    {"dilate_rows", dilate_rows, METH_VARARGS, "dilate_rows(grid, out, size): a running any along each row"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_grid_transforms",
    "Compiled grid transforms equal to scipy.ndimage's: the exact Euclidean distance transform, labels, row maxima.",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__grid_transforms(void)
{
    return PyModule_Create(&module);
}
