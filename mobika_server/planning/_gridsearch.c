/* Compiled 8-connected grid searches: A* for the global planner, a bounded Dijkstra for the approach wavefront.
 *
 * Both run on a row-major grid of h x w cells. Arrays come in through the buffer protocol (no numpy headers)
 * and the search runs without the GIL.
 *
 * astar(costs, start, goal, delta) -> (cost, path): costs is float64 (h, w); a step from u to a neighbour v
 * costs its length (1 or sqrt 2 cells) times costs[v], inf = blocked. The heuristic is the octile distance times
 * delta, the smallest cell cost (the caller's costs.min()): admissible and consistent, so the first time the goal
 * is popped its length is optimal (a closed cell is never reopened). Equal keys pop the cell nearer the straight
 * start-goal line first, then the smaller cell index: deterministic, and of equally cheap paths the one found
 * keeps near that line instead of running diagonal first. Returns (inf, b"") if the goal is unreachable,
 * otherwise the path's flat cell indices start..goal as int64 bytes.
 *
 * dijkstra(ok, out, seeds, lengths, straight, diagonal, limit): lengths of the shortest 8-connected paths
 * through cells where ok (bool/uint8 (h, w)) is set, starting from the seed cells (flat int64 indices) at
 * their given lengths; a step weighs straight or diagonal; lengths above limit stay inf. Writes the float64
 * (h, w) out. Seeds need not be ok cells: paths leave them but never enter a cell that is not ok.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const int DR[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
static const int DC[8] = {-1, 0, 1, -1, 1, -1, 0, 1};

/* An array with room for one more item after `size`: `items` itself, or grown twofold (NULL if memory ran out,
 * `items` then still valid). */
static void *room(void *items, Py_ssize_t *cap, Py_ssize_t size, size_t item)
{
    if (size < *cap)
        return items;
    Py_ssize_t more = *cap ? 2 * *cap : 256;
    void *grown = realloc(items, (size_t)more * item);
    if (grown)
        *cap = more;
    return grown;
}

typedef struct {
    double key;
    float tie; /* equal keys pop the smaller tie first, then the smaller cell */
    int32_t cell;
} Entry;

/* The A*'s open set, an indexed binary min-heap of (key, tie, cell): pos[cell] is the cell's slot while it is
 * queued, so a shorter length found for a queued cell moves its entry up (decrease-key) instead of queueing it
 * again (with lazy deletion, 43 % of the pops on willow were stale entries). */
typedef struct {
    Entry *items;
    int32_t *pos;
    Py_ssize_t size, cap;
} Heap;

static inline int before(const Entry *a, const Entry *b)
{
    if (a->key != b->key)
        return a->key < b->key;
    if (a->tie != b->tie)
        return a->tie < b->tie;
    return a->cell < b->cell;
}

static inline void place(Heap *heap, Py_ssize_t i, Entry e)
{
    heap->items[i] = e;
    heap->pos[e.cell] = (int32_t)i;
}

/* Place e at slot i or above it, moving larger parents down. */
static void sift_up(Heap *heap, Py_ssize_t i, Entry e)
{
    for (Py_ssize_t up; i > 0 && before(&e, &heap->items[up = (i - 1) / 2]); i = up)
        place(heap, i, heap->items[up]);
    place(heap, i, e);
}

/* Queue a cell (queued = 0) or lower the key of a queued one (queued = 1); returns -1 if memory ran out. */
static int heap_set(Heap *heap, double key, float tie, Py_ssize_t cell, int queued)
{
    Entry e = {key, tie, (int32_t)cell};
    if (queued) {
        sift_up(heap, heap->pos[cell], e);
        return 0;
    }
    Entry *items = room(heap->items, &heap->cap, heap->size, sizeof(Entry));
    if (!items)
        return -1;
    heap->items = items;
    sift_up(heap, heap->size++, e);
    return 0;
}

/* Remove the smallest entry and return its cell: move the last entry to the root and sift it down. */
static Py_ssize_t heap_pop(Heap *heap)
{
    Py_ssize_t top = heap->items[0].cell;
    Entry last = heap->items[--heap->size];
    Py_ssize_t i = 0, n = heap->size;
    if (!n)
        return top;
    for (;;) {
        Py_ssize_t child = 2 * i + 1;
        if (child >= n)
            break;
        if (child + 1 < n && before(&heap->items[child + 1], &heap->items[child]))
            child++;
        if (!before(&heap->items[child], &last))
            break;
        place(heap, i, heap->items[child]);
        i = child;
    }
    place(heap, i, last);
    return top;
}

/* Get a C-contiguous buffer of ndim dimensions whose format is one of `formats` with this itemsize. */
static int get_array(PyObject *obj, Py_buffer *view, const char *name, const char *formats, Py_ssize_t itemsize,
                     int ndim, int writable)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "%s must be a C-contiguous%s array", name, writable ? " writable" : "");
        return -1;
    }
    const char *fmt = view->format ? view->format : "B";
    if (*fmt == '<' || *fmt == '=' || *fmt == '@')
        fmt++;
    if (view->itemsize != itemsize || strlen(fmt) != 1 || !strchr(formats, *fmt)) {
        PyErr_Format(PyExc_TypeError, "%s must hold %zd-byte items of format '%s' (got '%s')", name, itemsize,
                     formats, view->format ? view->format : "B");
        PyBuffer_Release(view);
        return -1;
    }
    if (view->ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "%s must have %d dimension(s) (got %d)", name, ndim, view->ndim);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* The A* described at the top; returns the goal's length (inf if unreached), -1 if memory ran out. */
static double astar_run(const double *costs, Py_ssize_t h, Py_ssize_t w, Py_ssize_t start, Py_ssize_t goal,
                        double delta, double *g, int8_t *from, int32_t *pos)
{
    const double sqrt2 = 1.41421356237309504880, octile = sqrt2 - 1.0;
    Py_ssize_t gr = goal / w, gc = goal % w, sr = start / w, sc = start % w;
    double across = start == goal ? 0.0 : 1.0 / hypot((double)(gr - sr), (double)(gc - sc));
    /* from[i]: -1 unseen, 0..7 the direction it was last reached by (open), that + 8 once closed */
    memset(from, -1, (size_t)(h * w));
    Heap heap = {NULL, pos, 0, 0};
    g[start] = 0.0;
    from[start] = 0; /* its direction is never read: the path walk stops at the start */
    if (heap_set(&heap, 0.0, 0.0f, start, 0) < 0)
        return -1.0;
    double found = INFINITY;
    while (heap.size) {
        Py_ssize_t u = heap_pop(&heap);
        if (u == goal) {
            found = g[u];
            break;
        }
        from[u] = (int8_t)(from[u] + 8);
        Py_ssize_t r = u / w, c = u % w;
        int inner = r > 0 && r < h - 1 && c > 0 && c < w - 1;
        double gu = g[u];
        for (int k = 0; k < 8; k++) {
            Py_ssize_t vr = r + DR[k], vc = c + DC[k];
            if (!inner && (vr < 0 || vr >= h || vc < 0 || vc >= w))
                continue;
            Py_ssize_t v = u + DR[k] * w + DC[k];
            double cost = costs[v];
            if (!(cost < INFINITY) || from[v] >= 8)
                continue;
            double gv = gu + ((DR[k] && DC[k]) ? sqrt2 : 1.0) * cost;
            int queued = from[v] >= 0;
            if (queued && gv >= g[v])
                continue;
            g[v] = gv;
            from[v] = (int8_t)k;
            Py_ssize_t dr = vr > gr ? vr - gr : gr - vr, dc = vc > gc ? vc - gc : gc - vc;
            double hv = delta * ((double)(dr > dc ? dr : dc) + octile * (double)(dr > dc ? dc : dr));
            double off = fabs((double)((vr - sr) * (gc - sc) - (vc - sc) * (gr - sr))) * across;
            if (heap_set(&heap, gv + hv, (float)off, v, queued) < 0) {
                free(heap.items);
                return -1.0;
            }
        }
    }
    free(heap.items);
    return found;
}

static PyObject *astar(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *costs_obj;
    Py_ssize_t sr, sc, gr, gc;
    double delta;
    if (!PyArg_ParseTuple(args, "O(nn)(nn)d:astar", &costs_obj, &sr, &sc, &gr, &gc, &delta))
        return NULL;
    if (!(delta > 0.0))
        return PyErr_Format(PyExc_ValueError, "delta (the smallest cell cost) must be positive");
    Py_buffer costs;
    if (get_array(costs_obj, &costs, "costs", "d", 8, 2, 0) < 0)
        return NULL;
    Py_ssize_t h = costs.shape[0], w = costs.shape[1];
    if (h * w > INT32_MAX) {
        PyBuffer_Release(&costs);
        return PyErr_Format(PyExc_ValueError, "costs has more than 2**31 - 1 cells");
    }
    if (sr < 0 || sr >= h || sc < 0 || sc >= w || gr < 0 || gr >= h || gc < 0 || gc >= w) {
        PyBuffer_Release(&costs);
        return PyErr_Format(PyExc_ValueError, "start and goal must be cells of the %zd x %zd costs", h, w);
    }
    Py_ssize_t n = h * w, start = sr * w + sc, goal = gr * w + gc;
    double *g = malloc((size_t)n * sizeof(double));
    int8_t *from = malloc((size_t)n);
    int32_t *pos = malloc((size_t)n * sizeof(int32_t));
    double found = -1.0;
    if (g && from && pos) {
        Py_BEGIN_ALLOW_THREADS
        found = astar_run(costs.buf, h, w, start, goal, delta, g, from, pos);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&costs);
    free(g);
    free(pos);
    PyObject *result = NULL;
    if (found < 0.0) {
        PyErr_NoMemory();
    } else if (!(found < INFINITY)) {
        result = Py_BuildValue("(dy#)", found, "", (Py_ssize_t)0);
    } else {
        /* walk the directions back from the goal, then reverse into start..goal */
        Py_ssize_t steps = 0;
        for (Py_ssize_t v = goal; v != start; v -= DR[from[v] & 7] * w + DC[from[v] & 7])
            steps++;
        PyObject *path = PyBytes_FromStringAndSize(NULL, (steps + 1) * (Py_ssize_t)sizeof(int64_t));
        if (path) {
            int64_t *cells = (int64_t *)PyBytes_AS_STRING(path);
            Py_ssize_t v = goal;
            for (Py_ssize_t i = steps; i >= 0; i--) {
                cells[i] = v;
                if (i)
                    v -= DR[from[v] & 7] * w + DC[from[v] & 7];
            }
            result = Py_BuildValue("(dN)", found, path);
        }
    }
    free(from);
    return result;
}

typedef struct {
    double length;
    int32_t cell;
} Seed;

static int seed_order(const void *a, const void *b)
{
    const Seed *x = a, *y = b;
    if (x->length != y->length)
        return x->length < y->length ? -1 : 1;
    return (x->cell > y->cell) - (x->cell < y->cell);
}

typedef struct {
    int32_t *cells;
    Py_ssize_t size, cap;
} Bucket;

static int bucket_add(Bucket *bucket, Py_ssize_t cell)
{
    int32_t *cells = room(bucket->cells, &bucket->cap, bucket->size, sizeof(int32_t));
    if (!cells)
        return -1;
    bucket->cells = cells;
    bucket->cells[bucket->size++] = (int32_t)cell;
    return 0;
}

/* The bounded Dijkstra described at the top, on Dial's bucket queue: bucket b holds the cells whose length lies in
 * [b, b + 1) x width, width just under the shorter step. A cell of the lowest open bucket is final: a path into it
 * through a cell not yet settled (one of at least b x width) adds a step, so it ends at or beyond (b + 1) x width.
 * The bucket's cells are settled in the order they came, each length the smallest of its settled neighbours'
 * lengths plus the step, as in any Dijkstra (the same floating-point values). A ring of a few buckets holds
 * every length a step can reach; the seeds, sorted, join as the sweep reaches their buckets. Returns -1 if
 * memory ran out. */
static int dijkstra_run(const uint8_t *ok, double *dist, Py_ssize_t h, Py_ssize_t w, const int64_t *seeds,
                        const double *lengths, Py_ssize_t count, double straight, double diagonal, double limit)
{
    const double width = (straight < diagonal ? straight : diagonal) * (1.0 - 1e-9);
    const Py_ssize_t ring = (Py_ssize_t)ceil((straight > diagonal ? straight : diagonal) / width) + 2;
    Py_ssize_t n = h * w, m = 0, next = 0, queued = 0;
    uint8_t *closed = calloc((size_t)n, 1);
    Seed *order = malloc((size_t)(count ? count : 1) * sizeof(Seed));
    Bucket *buckets = calloc((size_t)ring, sizeof(Bucket));
    int status = closed && order && buckets ? 0 : -1;
    for (Py_ssize_t i = 0; i < n; i++)
        dist[i] = INFINITY;
    for (Py_ssize_t i = 0; i < count && status == 0; i++)
        if (lengths[i] <= limit)
            order[m++] = (Seed){lengths[i], (int32_t)seeds[i]};
    if (status == 0)
        qsort(order, (size_t)m, sizeof(Seed), seed_order);
    int64_t b = 0;
    while (status == 0 && (next < m || queued)) {
        if (!queued)
            b = (int64_t)floor(order[next].length / width);
        for (; next < m && (int64_t)floor(order[next].length / width) <= b; next++) {
            Py_ssize_t s = order[next].cell;
            if (order[next].length < dist[s]) {
                dist[s] = order[next].length;
                status |= bucket_add(&buckets[b % ring], s);
                queued++;
            }
        }
        Bucket *current = &buckets[b % ring];
        for (Py_ssize_t i = 0; i < current->size && status == 0; i++) {
            Py_ssize_t u = current->cells[i];
            if (closed[u])
                continue;
            closed[u] = 1;
            Py_ssize_t r = u / w, c = u % w;
            for (int k = 0; k < 8; k++) {
                Py_ssize_t vr = r + DR[k], vc = c + DC[k];
                if (vr < 0 || vr >= h || vc < 0 || vc >= w)
                    continue;
                Py_ssize_t v = vr * w + vc;
                if (!ok[v] || closed[v])
                    continue;
                double dv = dist[u] + ((DR[k] && DC[k]) ? diagonal : straight);
                if (dv <= limit && dv < dist[v]) {
                    dist[v] = dv;
                    status |= bucket_add(&buckets[(int64_t)floor(dv / width) % ring], v);
                    queued++;
                }
            }
        }
        queued -= current->size;
        current->size = 0;
        b++;
    }
    for (Py_ssize_t i = 0; buckets && i < ring; i++)
        free(buckets[i].cells);
    free(buckets);
    free(order);
    free(closed);
    return status;
}

static PyObject *dijkstra(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *ok_obj, *out_obj, *seeds_obj, *lengths_obj;
    double straight, diagonal, limit;
    if (!PyArg_ParseTuple(args, "OOOOddd:dijkstra", &ok_obj, &out_obj, &seeds_obj, &lengths_obj, &straight,
                          &diagonal, &limit))
        return NULL;
    if (!(straight > 0.0) || !(diagonal > 0.0) || !(straight < INFINITY) || !(diagonal < INFINITY))
        return PyErr_Format(PyExc_ValueError, "straight and diagonal step lengths must be positive and finite");
    if (!(limit >= 0.0) || !(limit / (straight < diagonal ? straight : diagonal) < 1e15))
        return PyErr_Format(PyExc_ValueError, "limit must be >= 0 and below 1e15 shorter steps");
    Py_buffer ok, out, seeds, lengths;
    if (get_array(ok_obj, &ok, "ok", "?B", 1, 2, 0) < 0)
        return NULL;
    if (get_array(out_obj, &out, "out", "d", 8, 2, 1) < 0)
        goto release_ok;
    if (get_array(seeds_obj, &seeds, "seeds", "qlQL", 8, 1, 0) < 0)
        goto release_out;
    if (get_array(lengths_obj, &lengths, "lengths", "d", 8, 1, 0) < 0)
        goto release_seeds;
    Py_ssize_t h = ok.shape[0], w = ok.shape[1], count = seeds.shape[0];
    if (h * w > INT32_MAX) {
        PyErr_Format(PyExc_ValueError, "ok has more than 2**31 - 1 cells");
        goto release_all;
    }
    if (out.shape[0] != h || out.shape[1] != w) {
        PyErr_Format(PyExc_ValueError, "out must have ok's shape (%zd, %zd)", h, w);
        goto release_all;
    }
    if (lengths.shape[0] != count) {
        PyErr_Format(PyExc_ValueError, "lengths must have one entry per seed (%zd)", count);
        goto release_all;
    }
    const int64_t *cells = seeds.buf;
    const double *starts = lengths.buf;
    for (Py_ssize_t i = 0; i < count; i++) {
        if (cells[i] < 0 || cells[i] >= h * w) {
            PyErr_Format(PyExc_ValueError, "seeds must be flat indices of ok's %zd cells", h * w);
            goto release_all;
        }
        if (!(starts[i] >= 0.0)) {
            PyErr_Format(PyExc_ValueError, "lengths must be >= 0 (seed %zd)", i);
            goto release_all;
        }
    }
    int status;
    Py_BEGIN_ALLOW_THREADS
    status = dijkstra_run(ok.buf, out.buf, h, w, cells, starts, count, straight, diagonal, limit);
    Py_END_ALLOW_THREADS
    if (status < 0)
        PyErr_NoMemory();
release_all:
    PyBuffer_Release(&lengths);
release_seeds:
    PyBuffer_Release(&seeds);
release_out:
    PyBuffer_Release(&out);
release_ok:
    PyBuffer_Release(&ok);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"astar", astar, METH_VARARGS, "astar(costs, start, goal, delta) -> (cost, path bytes of int64 flat cells)"},
    {"dijkstra", dijkstra, METH_VARARGS,
     "dijkstra(ok, out, seeds, lengths, straight, diagonal, limit): bounded 8-connected path lengths into out"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_gridsearch", "Compiled 8-connected grid searches: A* and a bounded Dijkstra.", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__gridsearch(void)
{
    return PyModule_Create(&module);
}
