/* Compiled 8-connected grid searches: A* for the global planner, a bounded Dijkstra for the approach wavefront;
 * the path smoother's shortcut search.
 *
 * They run on a row-major grid of h x w cells. Arrays come in through the buffer protocol (no numpy headers)
 * and the search runs without the GIL.
 *
 * astar(costs, start, goal, delta) -> (cost, path): costs is float64 (h, w); a step from u to a neighbour v
 * costs its length (1 or sqrt 2 cells) times costs[v], inf = blocked. The heuristic is the octile distance times
 * delta, the smallest cell cost (the caller's costs.min()): admissible and consistent, so the first time the goal
 * is popped its length is optimal (a closed cell is never reopened). Equal keys pop the cell nearer the straight
 * start-goal line first, then the smaller cell index: deterministic, and of equally cheap paths the one found
 * keeps near that line instead of running diagonal first. Returns (inf, b"") if the goal is unreachable,
 * otherwise the path's flat cell indices start..goal as int64 bytes. On a corner-to-corner query of a 1000²
 * office the A* pops 88 % of the traversable cells (the walls between rooms and corridors make the octile bound
 * weak; scipy's oracle-exit Dijkstra settles 99.5 %, a bidirectional Dijkstra would settle 88 % too), so the
 * time is per pop: the open set is a ring of buckets a sixteenth of delta wide in front of a 4-ary heap of
 * 128-bit keys that holds only the lowest buckets, and the costs are read as one byte a cell.
 *
 * dijkstra(ok, out, seeds, lengths, straight, diagonal, limit): lengths of the shortest 8-connected paths
 * through cells where ok (bool/uint8 (h, w)) is set, starting from the seed cells (flat int64 indices) at
 * their given lengths; a step weighs straight or diagonal; lengths above limit stay inf. Writes the float64
 * (h, w) out. Seeds need not be ok cells: paths leave them but never enter a cell that is not ok.
 *
 * shortcut(costs, points, seg_max, seg_int, prefix, origin, res): the path smoother's line-of-sight shortcuts
 * (smoothing.shortcut, its numpy arithmetic step for step), one candidate segment at a time without numpy calls.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../_buffers.h"

static const int DR[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
static const int DC[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
static const double MAX_RING = 65536.0; /* the A*'s ring of buckets at most (a wide cost range widens them) */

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

/* A queued cell: (key, tie, cell) packed into one unsigned 128-bit number whose order is theirs. Keys and ties
 * are never negative, and the bits of a non-negative double or float order as its value does, so the key's bits
 * are the high 64 bits, the tie's the next 32, the cell the low 32: one comparison, where three branched. Equal
 * keys pop the smaller tie first, then the smaller cell. */
typedef unsigned __int128 Entry;

static inline Entry entry(double key, float tie, Py_ssize_t cell)
{
    uint64_t k;
    uint32_t t;
    memcpy(&k, &key, sizeof k);
    memcpy(&t, &tie, sizeof t);
    return (Entry)k << 64 | (Entry)t << 32 | (uint32_t)cell;
}

static inline Py_ssize_t entry_cell(Entry e)
{
    return (Py_ssize_t)(uint32_t)e;
}

/* What the A* keeps of a seen cell: its length and, while it is queued, its slot in the heap. */
typedef struct {
    double g;
    int32_t pos;
} Seen;

/* The A*'s open set, an indexed 4-ary min-heap of (key, tie, cell): seen[cell].pos is the cell's slot while it
 * is queued, so a shorter length found for a queued cell moves its entry up (decrease-key) instead of queueing it
 * again (with lazy deletion, 43 % of the pops on willow were stale entries). Slot i's children are 4i+1..4i+4,
 * one 64-byte cache line (the array starts 3 entries past an aligned address): half the levels of a binary heap,
 * so half the moves, each of which writes a cell's slot at a scattered address. Keys are totally ordered
 * (key, tie, cell), so any heap pops them in the same order. */
typedef struct {
    Entry *items, *base;
    Seen *seen;
    Py_ssize_t size, cap;
} Heap;

static inline void place(Heap *heap, Py_ssize_t i, Entry e)
{
    heap->items[i] = e;
    heap->seen[entry_cell(e)].pos = (int32_t)i;
}

/* Place e at slot i or above it, moving larger parents down. */
static void sift_up(Heap *heap, Py_ssize_t i, Entry e)
{
    for (Py_ssize_t up; i > 0 && e < heap->items[up = (i - 1) / 4]; i = up)
        place(heap, i, heap->items[up]);
    place(heap, i, e);
}

/* Room for one more entry, the array kept 3 entries past a 64-byte boundary; -1 if memory ran out. */
static int heap_room(Heap *heap)
{
    if (heap->size < heap->cap)
        return 0;
    Py_ssize_t more = heap->cap ? 2 * heap->cap : 1024;
    Entry *base = aligned_alloc(64, (size_t)(more + 4) * sizeof(Entry));
    if (!base)
        return -1;
    if (heap->size)
        memcpy(base + 3, heap->items, (size_t)heap->size * sizeof(Entry));
    free(heap->base);
    heap->base = base;
    heap->items = base + 3;
    heap->cap = more;
    return 0;
}

/* Queue a cell (queued = 0) or lower the key of a queued one (queued = 1); returns -1 if memory ran out. */
static int heap_set(Heap *heap, double key, float tie, Py_ssize_t cell, int queued)
{
    Entry e = entry(key, tie, cell);
    if (queued) {
        sift_up(heap, heap->seen[cell].pos, e);
        return 0;
    }
    if (heap_room(heap) < 0)
        return -1;
    sift_up(heap, heap->size++, e);
    return 0;
}

/* Remove the smallest entry and return its cell: move the hole at the root down along the smallest children to
 * the bottom, then the last entry up from there into it (it belongs near the bottom: fewer comparisons than
 * sifting it down from the root). */
static Py_ssize_t heap_pop(Heap *heap)
{
    Entry *items = heap->items;
    Py_ssize_t top = entry_cell(items[0]);
    Entry last = items[--heap->size];
    Py_ssize_t i = 0, n = heap->size;
    if (!n)
        return top;
    for (Py_ssize_t first; (first = 4 * i + 1) < n;) {
        Py_ssize_t child = first, end = first + 4 < n ? first + 4 : n;
        for (Py_ssize_t k = first + 1; k < end; k++)
            if (items[k] < items[child])
                child = k;
        place(heap, i, items[child]);
        i = child;
    }
    sift_up(heap, i, last);
    return top;
}

/* The A*'s open set as a whole: the heap holds the entries of keys up to bucket `now` (buckets `width` wide), the
 * later ones wait unsorted in a ring of buckets (a step raises the key by at most `span`, so `ring` buckets hold
 * every key a pop can queue) and join the heap when the heap runs dry, so the heap stays small and a far key is
 * queued without comparisons. A lowered key that moves to another bucket leaves its old entry behind, skipped when
 * its bucket joins (the cell is closed or in the heap, or its key is no longer that entry's). Keys of different
 * buckets are ordered as the buckets, so the heap's first is the first of all: the pops are the heap's alone. */
typedef struct {
    Heap heap;
    Entry **buckets;
    Py_ssize_t *sizes, *caps;
    int64_t now, ring, waiting;
    double width;
} Queue;

static inline int64_t bucket_of(const Queue *q, double key)
{
    return (int64_t)(key / q->width);
}

static int queue_init(Queue *q, Seen *seen, double width, double span, double first)
{
    memset(q, 0, sizeof *q);
    q->heap.seen = seen;
    q->width = width;
    q->ring = (int64_t)ceil(span / width) + 3;
    q->now = bucket_of(q, first);
    q->buckets = calloc((size_t)q->ring, sizeof(Entry *));
    q->sizes = calloc((size_t)q->ring, sizeof(Py_ssize_t));
    q->caps = calloc((size_t)q->ring, sizeof(Py_ssize_t));
    return q->buckets && q->sizes && q->caps ? 0 : -1;
}

static void queue_free(Queue *q)
{
    for (int64_t i = 0; q->buckets && i < q->ring; i++)
        free(q->buckets[i]);
    free(q->buckets);
    free(q->sizes);
    free(q->caps);
    free(q->heap.base);
}

/* Queue a cell or lower its key (queued = 1); -1 if memory ran out. */
static int queue_set(Queue *q, double key, float tie, Py_ssize_t cell, int queued)
{
    int64_t b = bucket_of(q, key);
    if (b <= q->now)
        return heap_set(&q->heap, key, tie, cell, queued && q->heap.seen[cell].pos >= 0);
    int64_t slot = b % q->ring;
    Entry *items = room(q->buckets[slot], &q->caps[slot], q->sizes[slot], sizeof(Entry));
    if (!items)
        return -1;
    q->buckets[slot] = items;
    items[q->sizes[slot]++] = entry(key, tie, cell);
    q->heap.seen[cell].pos = -1;
    q->waiting++;
    return 0;
}

/* The costs as one byte a cell: code[i] indexes lut, 255 where blocked (not below inf). The planner's costs come
 * from a table of 256 values, so a byte holds them: the search then reads 1 MB for a million cells, not 8.
 * *top becomes the largest finite cost. Returns 0, or -1 if more than 255 finite values occur (the search then
 * reads the doubles). */
static int encode(const double *costs, Py_ssize_t n, uint8_t *code, double *lut, double *top)
{
    uint64_t keys[512];
    uint8_t slots[512];
    memset(slots, 0xff, sizeof slots);
    int count = 0;
    uint64_t last_bits = 0;
    uint8_t last = 255;
    int have_last = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        double c = costs[i];
        if (!(c < INFINITY)) {
            code[i] = 255;
            continue;
        }
        uint64_t bits;
        memcpy(&bits, &c, sizeof bits);
        if (have_last && bits == last_bits) {
            code[i] = last;
            continue;
        }
        unsigned slot = (unsigned)((bits * 0x9E3779B97F4A7C15ull) >> 55);
        while (slots[slot] != 255 && keys[slot] != bits)
            slot = (slot + 1) & 511;
        if (slots[slot] == 255) {
            if (count == 255)
                return -1;
            keys[slot] = bits;
            slots[slot] = (uint8_t)count;
            lut[count++] = c;
            *top = c > *top ? c : *top;
        }
        code[i] = last = slots[slot];
        last_bits = bits;
        have_last = 1;
    }
    return 0;
}

/* The heuristic: the octile distance from (vr, vc) to the goal (gr, gc) times delta. */
static inline double octile_h(Py_ssize_t vr, Py_ssize_t vc, Py_ssize_t gr, Py_ssize_t gc, double delta)
{
    Py_ssize_t dr = vr > gr ? vr - gr : gr - vr, dc = vc > gc ? vc - gc : gc - vc;
    return delta * ((double)(dr > dc ? dr : dc) + (1.41421356237309504880 - 1.0) * (double)(dr > dc ? dc : dr));
}

/* The A* described at the top; returns the goal's length (inf if unreached), -1 if memory ran out. */
static double astar_run(const double *costs, const uint8_t *code, const double *lut, double top, Py_ssize_t h,
                        Py_ssize_t w, Py_ssize_t start, Py_ssize_t goal, double delta, Seen *seen, int8_t *from)
{
    const double sqrt2 = 1.41421356237309504880;
    Py_ssize_t gr = goal / w, gc = goal % w, sr = start / w, sc = start % w;
    double across = start == goal ? 0.0 : 1.0 / hypot((double)(gr - sr), (double)(gc - sc));
    /* from[i]: -1 unseen, 0..7 the direction it was last reached by (open), that + 8 once closed */
    memset(from, -1, (size_t)(h * w));
    Queue q;
    double found = -1.0;
    /* buckets a sixteenth of delta wide, but at most MAX_RING of them: wider buckets for a wide cost range (the
     * pops are the same, the heap holds more) */
    double span = sqrt2 * (top + delta), width = delta / 16.0;
    if (span / width > MAX_RING)
        width = span / MAX_RING;
    if (queue_init(&q, seen, width, span, octile_h(sr, sc, gr, gc, delta)) < 0)
        goto done;
    seen[start].g = 0.0;
    from[start] = 0; /* its direction is never read: the path walk stops at the start */
    if (heap_set(&q.heap, 0.0, 0.0f, start, 0) < 0)
        goto done;
    found = INFINITY;
    for (;;) {
        while (!q.heap.size && q.waiting) { /* the next bucket joins the heap */
            int64_t slot = ++q.now % q.ring;
            Entry *items = q.buckets[slot];
            for (Py_ssize_t i = 0, n = q.sizes[slot]; i < n; i++) {
                Py_ssize_t v = entry_cell(items[i]);
                q.waiting--;
                if (from[v] >= 8 || seen[v].pos >= 0 || entry(seen[v].g + octile_h(v / w, v % w, gr, gc, delta), 0.0f, 0) >> 64 !=
                    items[i] >> 64)
                    continue;
                if (heap_room(&q.heap) < 0) {
                    found = -1.0;
                    goto done;
                }
                sift_up(&q.heap, q.heap.size++, items[i]);
            }
            q.sizes[slot] = 0;
        }
        if (!q.heap.size)
            break;
        Py_ssize_t u = heap_pop(&q.heap);
        if (u == goal) {
            found = seen[u].g;
            break;
        }
        from[u] = (int8_t)(from[u] + 8);
        Py_ssize_t r = u / w, c = u % w;
        int inner = r > 0 && r < h - 1 && c > 0 && c < w - 1;
        double gu = seen[u].g;
        for (int k = 0; k < 8; k++) {
            Py_ssize_t vr = r + DR[k], vc = c + DC[k];
            if (!inner && (vr < 0 || vr >= h || vc < 0 || vc >= w))
                continue;
            Py_ssize_t v = u + DR[k] * w + DC[k];
            double cost;
            if (code) {
                if (code[v] == 255 || from[v] >= 8)
                    continue;
                cost = lut[code[v]];
            } else {
                cost = costs[v];
                if (!(cost < INFINITY) || from[v] >= 8)
                    continue;
            }
            double gv = gu + ((DR[k] && DC[k]) ? sqrt2 : 1.0) * cost;
            int queued = from[v] >= 0;
            if (queued && gv >= seen[v].g)
                continue;
            seen[v].g = gv;
            from[v] = (int8_t)k;
            double off = fabs((double)((vr - sr) * (gc - sc) - (vc - sc) * (gr - sr))) * across;
            if (queue_set(&q, gv + octile_h(vr, vc, gr, gc, delta), (float)off, v, queued) < 0) {
                found = -1.0;
                goto done;
            }
        }
    }
done:
    queue_free(&q);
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
    Seen *seen = malloc((size_t)n * sizeof(Seen));
    int8_t *from = malloc((size_t)n);
    uint8_t *code = malloc((size_t)n);
    double lut[255], top = 0.0, found = -1.0;
    if (seen && from && code) {
        Py_BEGIN_ALLOW_THREADS
        if (encode(costs.buf, n, code, lut, &top) < 0) {
            free(code);
            code = NULL;
            for (Py_ssize_t i = 0; i < n; i++)
                if (((const double *)costs.buf)[i] < INFINITY && ((const double *)costs.buf)[i] > top)
                    top = ((const double *)costs.buf)[i];
        }
        found = astar_run(costs.buf, code, lut, top, h, w, start, goal, delta, seen, from);
        Py_END_ALLOW_THREADS
    }
    PyBuffer_Release(&costs);
    free(code);
    free(seen);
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

/* Whether a neighbour of cell s is an ok cell (a step can leave s). */
static inline int beside_ok(const uint8_t *ok, Py_ssize_t h, Py_ssize_t w, Py_ssize_t s)
{
    Py_ssize_t r = s / w, c = s % w;
    for (int k = 0; k < 8; k++) {
        Py_ssize_t vr = r + DR[k], vc = c + DC[k];
        if (vr >= 0 && vr < h && vc >= 0 && vc < w && ok[vr * w + vc])
            return 1;
    }
    return 0;
}

/* The bounded Dijkstra described at the top, on Dial's bucket queue: bucket b holds the cells whose length lies in
 * [b, b + 1) x width, width just under the shorter step. A cell of the lowest open bucket is final: a path into it
 * through a cell not yet settled (one of at least b x width) adds a step, so it ends at or beyond (b + 1) x width.
 * The bucket's cells are settled in the order they came, each length the smallest of its settled neighbours'
 * lengths plus the step, as in any Dijkstra (the same floating-point values). A ring of a few buckets holds
 * every length a step can reach; the seeds, sorted, join as the sweep reaches their buckets (a seed with no ok
 * neighbour only keeps its length: a later pass seeds every final cell, most of them inside). Returns -1 if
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
    for (Py_ssize_t i = 0; i < count && status == 0; i++) {
        Py_ssize_t s = seeds[i];
        if (!(lengths[i] <= limit))
            continue;
        if (beside_ok(ok, h, w, s)) {
            order[m++] = (Seed){lengths[i], (int32_t)s};
        } else if (lengths[i] < dist[s]) { /* no step leaves it: its length is its own, and nothing to sort */
            dist[s] = lengths[i];
        }
    }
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

/* The ray cast of sight.line_of_sight, its arithmetic step for step: for candidate i at (rows[i], cols[i]) and
 * sample fraction u[k], the point (row + (cr - row) u, col + (cc - col) u) counts where (1 - u) length[i] >
 * ignore and, with feet_radius >= 0, it lies farther than feet_radius from (fr, fc); it is blocked where the
 * window cell nearest it (clamped into the window, whose cell (0, 0) is (r0, c0)) is set. */
static void cast_run(const uint8_t *window, Py_ssize_t h, Py_ssize_t w, const int64_t *rows, const int64_t *cols,
                     const double *length, Py_ssize_t count, const double *u, Py_ssize_t steps, uint8_t *out,
                     Py_ssize_t r0, Py_ssize_t c0, double cr, double cc, double ignore, double fr, double fc,
                     double feet_radius)
{
    for (Py_ssize_t i = 0; i < count; i++) {
        double row = (double)rows[i], col = (double)cols[i], dr = cr - row, dc = cc - col;
        uint8_t blocked = 0;
        for (Py_ssize_t k = 0; k < steps && !blocked; k++) {
            if (!((1.0 - u[k]) * length[i] > ignore))
                continue;
            double sr = row + dr * u[k], sc = col + dc * u[k];
            if (feet_radius >= 0.0 && !(hypot(sr - fr, sc - fc) > feet_radius))
                continue;
            Py_ssize_t ir = (Py_ssize_t)floor(sr + 0.5) - r0, ic = (Py_ssize_t)floor(sc + 0.5) - c0;
            ir = ir < 0 ? 0 : (ir > h - 1 ? h - 1 : ir);
            ic = ic < 0 ? 0 : (ic > w - 1 ? w - 1 : ic);
            blocked = window[ir * w + ic] != 0;
        }
        out[i] = blocked;
    }
}

static PyObject *cast(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *window_obj, *rows_obj, *cols_obj, *length_obj, *u_obj, *out_obj;
    Py_ssize_t r0, c0;
    double cr, cc, ignore, fr, fc, feet_radius;
    if (!PyArg_ParseTuple(args, "OOOOOO(nn)(dd)d(ddd):cast", &window_obj, &rows_obj, &cols_obj, &length_obj,
                          &u_obj, &out_obj, &r0, &c0, &cr, &cc, &ignore, &fr, &fc, &feet_radius))
        return NULL;
    Py_buffer views[6];
    PyObject *const objs[6] = {window_obj, rows_obj, cols_obj, length_obj, u_obj, out_obj};
    const char *const names[6] = {"window", "rows", "cols", "length", "u", "out"};
    const char *const formats[6] = {"?B", "qlQL", "qlQL", "d", "d", "?B"};
    const Py_ssize_t sizes[6] = {1, 8, 8, 8, 8, 1};
    const int ndims[6] = {2, 1, 1, 1, 1, 1}, writable[6] = {0, 0, 0, 0, 0, 1};
    int got = get_arrays(objs, views, 6, names, formats, sizes, ndims, writable);
    if (got == 6) {
        Py_ssize_t count = views[1].shape[0];
        if (views[0].shape[0] < 1 || views[0].shape[1] < 1)
            PyErr_Format(PyExc_ValueError, "window must not be empty");
        else if (views[2].shape[0] != count || views[3].shape[0] != count || views[5].shape[0] != count)
            PyErr_Format(PyExc_ValueError, "rows, cols, length and out must have one entry per candidate");
        else {
            Py_BEGIN_ALLOW_THREADS
            cast_run(views[0].buf, views[0].shape[0], views[0].shape[1], views[1].buf, views[2].buf, views[3].buf,
                     count, views[4].buf, views[4].shape[0], views[5].buf, r0, c0, cr, cc, ignore, fr, fc,
                     feet_radius);
            Py_END_ALLOW_THREADS
        }
    }
    release_arrays(views, got);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

/* spans(mask, lo, hi, col0): set mask[i, j] where lo[i] <= col0 + j <= hi[i] (the wavefront's ellipses, a span of
 * columns a row; lo may be inf: none). */
static PyObject *spans(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *mask_obj, *lo_obj, *hi_obj;
    Py_ssize_t col0;
    if (!PyArg_ParseTuple(args, "OOOn:spans", &mask_obj, &lo_obj, &hi_obj, &col0))
        return NULL;
    Py_buffer views[3];
    PyObject *const objs[3] = {mask_obj, lo_obj, hi_obj};
    const char *const names[3] = {"mask", "lo", "hi"}, *const formats[3] = {"?B", "d", "d"};
    const Py_ssize_t sizes[3] = {1, 8, 8};
    const int ndims[3] = {2, 1, 1}, writable[3] = {1, 0, 0};
    int got = get_arrays(objs, views, 3, names, formats, sizes, ndims, writable);
    if (got == 3) {
        Py_ssize_t h = views[0].shape[0], w = views[0].shape[1];
        if (views[1].shape[0] != h || views[2].shape[0] != h) {
            PyErr_Format(PyExc_ValueError, "lo and hi must have one entry per row of mask (%zd)", h);
        } else {
            uint8_t *out = views[0].buf;
            const double *first = views[1].buf, *last = views[2].buf;
            for (Py_ssize_t i = 0; i < h; i++) {
                double a = ceil(first[i]) - (double)col0, b = floor(last[i]) - (double)col0;
                if (!(a <= b) || b < 0.0 || a > (double)(w - 1))
                    continue;
                Py_ssize_t j0 = a < 0.0 ? 0 : (Py_ssize_t)a, j1 = b > (double)(w - 1) ? w - 1 : (Py_ssize_t)b;
                memset(out + i * w + j0, 1, (size_t)(j1 - j0 + 1));
            }
        }
    }
    release_arrays(views, got);
    if (PyErr_Occurred())
        return NULL;
    Py_RETURN_NONE;
}

/* numpy's float64 sum of a[0..n) (pairwise, as ``ndarray.sum`` adds a contiguous run: eight partial sums in blocks
 * of up to 128, halves beyond): the same bits for the non-negative values summed here (0.0 + it, as a reduction
 * starts from its identity, only turns -0.0 into 0.0). */
static double pairwise_sum(const double *a, Py_ssize_t n)
{
    if (n < 8) {
        double res = 0.0;
        for (Py_ssize_t i = 0; i < n; i++)
            res += a[i];
        return res;
    }
    if (n <= 128) {
        double r[8];
        Py_ssize_t i;
        for (int j = 0; j < 8; j++)
            r[j] = a[j];
        for (i = 8; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++)
                r[j] += a[i + j];
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++)
            res += a[i];
        return res;
    }
    Py_ssize_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

/* The grid-line crossings (line - p) / d of one axis within (0, 1), ascending, into out; returns how many. */
static Py_ssize_t crossings(double p, double q, double d, Py_ssize_t k, double *out)
{
    Py_ssize_t m = 0;
    double first = floor(p < q ? p : q);
    for (Py_ssize_t j = 1; j <= k; j++) {
        double t = ((first + (double)j) - p) / d;
        if (t > 0.0 && t < 1.0)
            out[m++] = t;
    }
    if (d < 0.0) /* the lines count up, so t counts down */
        for (Py_ssize_t i = 0; i < m / 2; i++) {
            double x = out[i];
            out[i] = out[m - 1 - i];
            out[m - 1 - i] = x;
        }
    return m;
}

/* The scratch of segment(): 2k + 2 cut fractions and 2k + 1 pieces for a segment of up to k - 1 cells a side. */
typedef struct {
    double *t, *tx, *ty, *v;
    Py_ssize_t k;
} Scratch;

static int scratch_room(Scratch *s, Py_ssize_t k)
{
    if (k <= s->k)
        return 0;
    double *t = realloc(s->t, (size_t)(6 * k + 3) * sizeof(double));
    if (!t)
        return -1;
    s->t = t;
    s->tx = t + 2 * k + 2;
    s->ty = s->tx + k;
    s->v = s->ty + k;
    s->k = k;
    return 0;
}

/* The cost of the cell holding (x, y) [cells from the origin]; inf off the grid (and for NaN). */
static inline double cell_cost(const double *costs, Py_ssize_t h, Py_ssize_t w, double x, double y)
{
    double fc = floor(x), fr = floor(y);
    if (fr >= 0.0 && fr < (double)h && fc >= 0.0 && fc < (double)w)
        return costs[(Py_ssize_t)fr * w + (Py_ssize_t)fc];
    return INFINITY;
}

/* smoothing.segment_costs for one segment (x0, y0)-(x1, y1) in cells from the origin, its arithmetic step for step:
 * the highest cost of the cells it crosses into *top and its cost-weighted length into *integral (the same bits).
 * The numpy version sorts [0, the crossings, 1 for every line not crossed, 1]: the two axes' crossings merged
 * are that order. Returns -1 if memory ran out. */
static int segment(const double *costs, Py_ssize_t h, Py_ssize_t w, double res, double x0, double y0, double x1,
                   double y1, Scratch *s, double *top, double *integral)
{
    double dx = x1 - x0, dy = y1 - y0, ax = fabs(dx), ay = fabs(dy), most = ax > ay ? ax : ay;
    Py_ssize_t k = (Py_ssize_t)ceil(most > 0.0 ? most : 0.0) + 1;
    if (scratch_room(s, k) < 0)
        return -1;
    Py_ssize_t mx = crossings(x0, x1, dx, k, s->tx), my = crossings(y0, y1, dy, k, s->ty), n = 1, i = 0, j = 0;
    double *t = s->t;
    t[0] = 0.0;
    while (i < mx || j < my)
        t[n++] = j >= my || (i < mx && s->tx[i] <= s->ty[j]) ? s->tx[i++] : s->ty[j++];
    while (n < 2 * k + 2)
        t[n++] = 1.0;
    double length = hypot(dx, dy) * res, best = -INFINITY, first = 0.0;
    int any = 0;
    for (Py_ssize_t p = 0; p < 2 * k + 1; p++) {
        double piece = (t[p + 1] - t[p]) * length, mid = 0.5 * (t[p] + t[p + 1]);
        double c = cell_cost(costs, h, w, x0 + mid * dx, y0 + mid * dy);
        s->v[p] = piece > 0.0 ? c * piece : 0.0;
        if (piece > 0.0) {
            any = 1;
            best = c > best ? c : best;
        }
        if (p == 0)
            first = c;
    }
    if (!any) { /* no piece has a length (a point): the first one is charged, as numpy's used[:, 0] */
        s->v[0] = first * ((t[1] - t[0]) * length);
        best = first;
    }
    *top = best;
    *integral = pairwise_sum(s->v, 2 * k + 1);
    return 0;
}

/* Whether shortcut() may replace points i..j by the straight segment i-j (see smoothing.shortcut); -1 if memory
 * ran out. */
static int acceptable(const double *costs, Py_ssize_t h, Py_ssize_t w, double res, const double *cx, const double *cy,
                      const double *seg_max, const double *seg_int, const double *prefix, Py_ssize_t i,
                      Py_ssize_t j, Scratch *s)
{
    if (j == i + 1)
        return 1;
    double top, integral, bound = -INFINITY;
    if (segment(costs, h, w, res, cx[i], cy[i], cx[j], cy[j], s, &top, &integral) < 0)
        return -1;
    for (Py_ssize_t k = i; k < j; k++)
        bound = seg_max[k] > bound ? seg_max[k] : bound;
    double budget = isfinite(prefix[j]) ? prefix[j] - prefix[i] : pairwise_sum(seg_int + i, j - i);
    return isfinite(top) && top <= bound && integral <= budget + 1e-9;
}

/* The greedy search of smoothing.shortcut over n points (cells from the origin in cx, cy): the kept indices into
 * keep, their count into *count; -1 if memory ran out. */
static int shortcut_run(const double *costs, Py_ssize_t h, Py_ssize_t w, double res, const double *cx,
                        const double *cy, Py_ssize_t n, const double *seg_max, const double *seg_int,
                        const double *prefix, int64_t *keep, Py_ssize_t *count)
{
    Scratch s = {NULL, NULL, NULL, NULL, 0};
    Py_ssize_t i = 0, kept = 1;
    int ok = 1;
    keep[0] = 0;
    while (ok >= 0 && i < n - 1) {
        Py_ssize_t lo = i + 1, hi = n, step = 2;
        while (ok >= 0 && hi == n) {
            Py_ssize_t j = i + step;
            if (j >= n - 1) {
                ok = acceptable(costs, h, w, res, cx, cy, seg_max, seg_int, prefix, i, n - 1, &s);
                if (ok > 0)
                    lo = n - 1;
                else
                    hi = n - 1;
                break;
            }
            ok = acceptable(costs, h, w, res, cx, cy, seg_max, seg_int, prefix, i, j, &s);
            if (ok > 0) {
                lo = j;
                step *= 2;
            } else {
                hi = j;
            }
        }
        while (ok >= 0 && hi - lo > 1) {
            Py_ssize_t mid = (lo + hi) / 2;
            ok = acceptable(costs, h, w, res, cx, cy, seg_max, seg_int, prefix, i, mid, &s);
            if (ok > 0)
                lo = mid;
            else
                hi = mid;
        }
        keep[kept++] = lo;
        i = lo;
    }
    free(s.t);
    *count = kept;
    return ok < 0 ? -1 : 0;
}

/* shortcut(costs, points, seg_max, seg_int, prefix, (ox, oy), res) -> the kept points' indices as int64 bytes. */
static PyObject *shortcut(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *objs[5];
    double ox, oy, res;
    if (!PyArg_ParseTuple(args, "OOOOO(dd)d:shortcut", &objs[0], &objs[1], &objs[2], &objs[3], &objs[4], &ox, &oy,
                          &res))
        return NULL;
    if (!(res > 0.0))
        return PyErr_Format(PyExc_ValueError, "res must be positive");
    Py_buffer views[5];
    const char *const names[5] = {"costs", "points", "seg_max", "seg_int", "prefix"};
    const char *const formats[5] = {"d", "d", "d", "d", "d"};
    const Py_ssize_t sizes[5] = {8, 8, 8, 8, 8};
    const int ndims[5] = {2, 2, 1, 1, 1}, writable[5] = {0, 0, 0, 0, 0};
    int got = get_arrays(objs, views, 5, names, formats, sizes, ndims, writable);
    PyObject *result = NULL;
    if (got == 5) {
        Py_ssize_t n = views[1].shape[0];
        if (views[1].shape[1] != 2 || n < 2)
            PyErr_Format(PyExc_ValueError, "points must be (n, 2) with n >= 2");
        else if (views[2].shape[0] != n - 1 || views[3].shape[0] != n - 1 || views[4].shape[0] != n)
            PyErr_Format(PyExc_ValueError, "seg_max and seg_int need n - 1 entries, prefix n (n = %zd)", n);
        else {
            double *cells = malloc((size_t)(2 * n) * sizeof(double));
            result = PyBytes_FromStringAndSize(NULL, n * (Py_ssize_t)sizeof(int64_t));
            if (!cells || !result) {
                Py_CLEAR(result);
                PyErr_NoMemory();
            } else {
                const double *pts = views[1].buf;
                Py_ssize_t count = 0;
                int status;
                Py_BEGIN_ALLOW_THREADS
                for (Py_ssize_t i = 0; i < n; i++) { /* (a - origin) / res, as segment_costs takes them */
                    cells[i] = (pts[2 * i] - ox) / res;
                    cells[n + i] = (pts[2 * i + 1] - oy) / res;
                }
                status = shortcut_run(views[0].buf, views[0].shape[0], views[0].shape[1], res, cells, cells + n, n,
                                      views[2].buf, views[3].buf, views[4].buf,
                                      (int64_t *)PyBytes_AS_STRING(result), &count);
                Py_END_ALLOW_THREADS
                if (status < 0) {
                    Py_CLEAR(result);
                    PyErr_NoMemory();
                } else {
                    _PyBytes_Resize(&result, count * (Py_ssize_t)sizeof(int64_t));
                }
            }
            free(cells);
        }
    }
    release_arrays(views, got);
    return result;
}

static PyMethodDef methods[] = {
    {"astar", astar, METH_VARARGS, "astar(costs, start, goal, delta) -> (cost, path bytes of int64 flat cells)"},
    {"dijkstra", dijkstra, METH_VARARGS,
     "dijkstra(ok, out, seeds, lengths, straight, diagonal, limit): bounded 8-connected path lengths into out"},
    {"spans", spans, METH_VARARGS, "spans(mask, lo, hi, col0): set mask[i, j] where lo[i] <= col0 + j <= hi[i]"},
    {"cast", cast, METH_VARARGS,
     "cast(window, rows, cols, length, u, out, (r0, c0), (cr, cc), ignore, (fr, fc, feet_radius)): blocked rays"},
    {"shortcut", shortcut, METH_VARARGS,
     "shortcut(costs, points, seg_max, seg_int, prefix, (ox, oy), res) -> kept indices (int64 bytes)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_gridsearch",
    "Compiled 8-connected grid searches (A* and a bounded Dijkstra), the line-of-sight ray cast, ellipse spans and"
    " the path smoother's shortcuts.", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__gridsearch(void)
{
    return PyModule_Create(&module);
}
