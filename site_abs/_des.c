/* The compiled event core of a surrogate run: the loop of site_abs.scheduler.Scheduler with the
 * SurrogateExecutor's protocol (begin / advance / pause / resume) fused into it.
 *
 * What stays in Python, called back from here, is the model both cores share: the dispatch rule
 * (add / pick), the path planner and the surrogate's sampling (walk length and time, tie timing).
 * This file owns what the Python scheduler and executor do around them: the calendar, precedence,
 * worker states and their intervals, the completion heap with pause / resume of the remaining work,
 * posture records per worked segment, and building the Event / StateInterval / PathRecord /
 * PostureExposure records. It does, operation for operation and in the same order, what those
 * Python methods do, so a run gives the same records to the last bit; site_abs/native_core.py
 * prepares the call and tests/test_native_core.py holds the two cores to that.
 *
 * Own events: at most one calendar boundary and one dispatch are pending at any time, so the
 * (time, priority, sequence) heap of the Python core reduces to two slots compared by (time, priority).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { S_OFF, S_IDLE, S_WAITING, S_WALKING, S_WORKING, S_BREAK, N_STATES };
enum { O_NONE, O_WALK, O_TIE };
enum { A_NONE, A_WAIT, A_IDLE };
enum { K_RELEASE, K_ASSIGN, K_DEPART, K_ARRIVE, K_START, K_FINISH, K_WAIT, K_IDLE, N_KINDS };

static const char *STATE_NAMES[N_STATES] = {"off", "idle", "waiting", "walking", "working", "break"};
static const char *KIND_NAMES[N_KINDS] = {"release", "assign", "depart", "arrive", "start", "finish", "wait", "idle"};

typedef struct {
    double t;
    long long seq;
    Py_ssize_t w;
    long long version;
} Entry;

typedef struct {
    /* scheduler side */
    double x, y;
    int state;
    double since;
    Py_ssize_t area; /* area index of the state, -1: "" */
    int order;       /* O_NONE | O_WALK | O_TIE */
    Py_ssize_t order_area;
    double order_start;
    int paused;
    int announced;
    int is_free;
    PyObject *path; /* the walk's path (owned) while a walk runs */
    /* executor side */
    int active;
    double work_s, done_s, seg_start;
    long long version;
    double timing[4]; /* approach, lower, tie, rise [s] */
    double post[16];  /* (duration, gt20, gt60, knee) per phase */
    /* fixed */
    int robot;
    Py_ssize_t n_kinds; /* -1: every kind */
    Py_ssize_t *kinds;
} Worker;

typedef struct {
    /* areas */
    Py_ssize_t n;
    PyObject **area_id;
    double *ax, *ay, *aheight;
    PyObject **aties_f; /* float(ties), owned */
    Py_ssize_t *akind, *agroup;
    long *remaining;
    Py_ssize_t *succ_start, *succ; /* CSR */
    long *group_members;
    Py_ssize_t *waiters_start, *waiters; /* CSR by group */
    long *blocked_by_kind;
    Py_ssize_t n_kinds;
    long blocked_left;
    long done;
    /* workers */
    Py_ssize_t nw;
    Worker *w;
    PyObject **wid, **tool; /* borrowed from the cfg lists, which outlive the run */
    PyObject *kinds_list;   /* list of per-worker kinds (or None) passed to pick */
    /* completion heap */
    Entry *heap;
    Py_ssize_t heap_n, heap_cap;
    long long ex_seq;
    /* own events */
    double cal_t;
    int cal_pending;
    PyObject *cal_kind; /* owned */
    double disp_t;
    int disp_pending;
    /* clock */
    double now;
    int open;
    long shifts_on, breaks_on; /* shifts and breaks begun and not ended */
    long long n_events;
    /* callbacks and sinks */
    PyObject *add, *pick, *walk, *unreachable, *tie;
    PyObject *transitions; /* owned iterator */
    PyObject *events, *events_append, *intervals, *paths, *postures;
    PyTypeObject *t_event, *t_interval, *t_path, *t_posture;
    PyObject *dispatch_name, *walk_label, *empty, *nan;
    PyObject *state_str[N_STATES], *kind_str[N_KINDS];
} Core;

/* --- records ------------------------------------------------------------------------------------ */

/* A NamedTuple instance built directly (what tuple.__new__(cls, items) does): items are stolen. */
static PyObject *record(PyTypeObject *type, Py_ssize_t n, PyObject **items) {
    PyObject *r = type->tp_alloc(type, n);
    if (r == NULL) {
        for (Py_ssize_t i = 0; i < n; i++) Py_XDECREF(items[i]);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (items[i] == NULL) { /* a failed PyFloat_FromDouble etc. */
            for (Py_ssize_t j = i + 1; j < n; j++) Py_XDECREF(items[j]);
            Py_DECREF(r);
            return NULL;
        }
        PyTuple_SET_ITEM(r, i, items[i]);
    }
    return r;
}

static PyObject *ref(PyObject *o) {
    Py_INCREF(o);
    return o;
}

static int append(PyObject *list, PyObject *item) {
    if (item == NULL) return -1;
    int rc = PyList_Append(list, item);
    Py_DECREF(item);
    return rc;
}

static PyObject *num(Core *c, double v) { return isnan(v) ? ref(c->nan) : PyFloat_FromDouble(v); }

/* emit(kind, worker, area, x, y, value, detail) of the Python scheduler; value/x/y NaN: the shared NaN. */
static int emit(Core *c, PyObject *kind, PyObject *worker, PyObject *area, double x, double y, PyObject *value,
                PyObject *detail) {
    PyObject *items[9] = {PyFloat_FromDouble(c->now), PyLong_FromLongLong(c->n_events), ref(kind),
                          ref(worker), ref(area), num(c, x), num(c, y), value, ref(detail)};
    PyObject *e = record(c->t_event, 9, items);
    if (e == NULL) return -1;
    c->n_events++;
    int rc;
    if (c->events_append == NULL) {
        rc = PyList_Append(c->events, e);
    } else {
        PyObject *res = PyObject_CallOneArg(c->events_append, e);
        rc = res == NULL ? -1 : 0;
        Py_XDECREF(res);
    }
    Py_DECREF(e);
    return rc;
}

static PyObject *area_str(Core *c, Py_ssize_t i) { return i < 0 ? c->empty : c->area_id[i]; }

static int set_state(Core *c, Py_ssize_t k, int state, Py_ssize_t area) {
    Worker *w = &c->w[k];
    if (state == w->state && area == w->area) return 0;
    if (w->state != S_OFF && c->now > w->since) {
        PyObject *items[5] = {ref(c->wid[k]), ref(c->state_str[w->state]), PyFloat_FromDouble(w->since),
                              PyFloat_FromDouble(c->now), ref(area_str(c, w->area))};
        if (append(c->intervals, record(c->t_interval, 5, items)) < 0) return -1;
    }
    w->state = state;
    w->since = c->now;
    w->area = area;
    return 0;
}

/* --- completion heap (ordered by time, then push sequence) ---------------------------------------- */

static int entry_lt(const Entry *a, const Entry *b) { return a->t < b->t || (a->t == b->t && a->seq < b->seq); }

static int heap_push(Core *c, double t, Py_ssize_t w, long long version) {
    if (c->heap_n == c->heap_cap) {
        Py_ssize_t cap = c->heap_cap ? 2 * c->heap_cap : 64;
        Entry *h = PyMem_Realloc(c->heap, (size_t)cap * sizeof(Entry));
        if (h == NULL) {
            PyErr_NoMemory();
            return -1;
        }
        c->heap = h;
        c->heap_cap = cap;
    }
    Entry e = {t, c->ex_seq++, w, version};
    Py_ssize_t i = c->heap_n++;
    while (i > 0) {
        Py_ssize_t p = (i - 1) / 2;
        if (!entry_lt(&e, &c->heap[p])) break;
        c->heap[i] = c->heap[p];
        i = p;
    }
    c->heap[i] = e;
    return 0;
}

static void heap_pop(Core *c) {
    Entry last = c->heap[--c->heap_n];
    Py_ssize_t i = 0, n = c->heap_n;
    for (;;) {
        Py_ssize_t l = 2 * i + 1, m = i;
        if (l >= n) break;
        if (l + 1 < n && entry_lt(&c->heap[l + 1], &c->heap[l])) l++;
        if (!entry_lt(&c->heap[l], &last)) break;
        c->heap[m] = c->heap[l];
        i = l;
    }
    if (n > 0) c->heap[i] = last;
}

static int valid(Core *c, const Entry *e) { return c->w[e->w].active && c->w[e->w].version == e->version; }

/* --- executor: posture, begin, pause, resume -------------------------------------------------------- */

/* surrogate.segment_posture over working time [w0, w1]; 0: no phase time in the span. */
static int segment_posture(const double *pp, double w0, double w1, double out[3]) {
    double g20 = 0.0, g60 = 0.0, knee = 0.0, span = 0.0, p0 = 0.0;
    for (int k = 0; k < 4; k++) {
        const double *ph = pp + 4 * k;
        double p1 = p0 + ph[0];
        double ov = (p1 < w1 ? p1 : w1) - (p0 > w0 ? p0 : w0);
        if (ov > 0) {
            g20 += ov * ph[1];
            g60 += ov * ph[2];
            knee += ov * ph[3];
            span += ov;
        }
        p0 = p1;
    }
    if (span <= 0) return 0;
    out[0] = g20 / span;
    out[1] = g60 / span;
    out[2] = knee / span;
    return 1;
}

/* SurrogateExecutor._segment_posture for worker k's tie order at time t. */
static int write_posture(Core *c, Py_ssize_t k, double t) {
    Worker *w = &c->w[k];
    if (w->order != O_TIE || t <= w->seg_start || w->robot) return 0;
    double w0 = w->done_s, w1 = w0 + (t - w->seg_start), sh[3];
    if (!segment_posture(w->post, w0, w->work_s <= w1 ? w->work_s : w1, sh)) return 0;
    Py_ssize_t i = w->order_area;
    PyObject *items[8] = {ref(c->wid[k]), ref(c->area_id[i]), PyFloat_FromDouble(c->aheight[i]),
                          PyFloat_FromDouble(w->seg_start), PyFloat_FromDouble(t), PyFloat_FromDouble(sh[0]),
                          PyFloat_FromDouble(sh[1]), PyFloat_FromDouble(sh[2])};
    return append(c->postures, record(c->t_posture, 8, items));
}

static int begin(Core *c, Py_ssize_t k, double work_s) {
    Worker *w = &c->w[k];
    w->version++; /* only grows: no stale heap entry can match a later order */
    w->active = 1;
    w->work_s = work_s;
    w->done_s = 0.0;
    w->seg_start = c->now;
    return heap_push(c, c->now + work_s, k, w->version);
}

/* Start worker k's tie order on area i now: tie timing and phase posture from the sampler. */
static int begin_tie(Core *c, Py_ssize_t k, Py_ssize_t i) {
    Worker *w = &c->w[k];
    PyObject *res = PyObject_CallFunction(c->tie, "nn", k, i);
    if (res == NULL) return -1;
    PyObject *timing, *post;
    if (!PyTuple_Check(res)) {
        PyErr_SetString(PyExc_TypeError, "native core: tie() must return a tuple");
        goto fail;
    }
    if (!PyArg_ParseTuple(res, "OO", &timing, &post)) goto fail;
    if (!PyTuple_Check(timing) || PyTuple_GET_SIZE(timing) != 4 || !PyTuple_Check(post) || PyTuple_GET_SIZE(post) != 4) {
        PyErr_SetString(PyExc_TypeError, "native core: tie() must return (TaskTiming, 4 phase postures)");
        goto fail;
    }
    for (int j = 0; j < 4; j++) {
        PyObject *ph = PyTuple_GET_ITEM(post, j);
        if (!PyTuple_Check(ph) || PyTuple_GET_SIZE(ph) != 4) {
            PyErr_SetString(PyExc_TypeError, "native core: a phase posture is (duration, gt20, gt60, knee)");
            goto fail;
        }
    }
    for (int j = 0; j < 4; j++) {
        if ((w->timing[j] = PyFloat_AsDouble(PyTuple_GET_ITEM(timing, j))) == -1.0 && PyErr_Occurred()) goto fail;
        PyObject *ph = PyTuple_GET_ITEM(post, j);
        for (int m = 0; m < 4; m++)
            if ((w->post[4 * j + m] = PyFloat_AsDouble(PyTuple_GET_ITEM(ph, m))) == -1.0 && PyErr_Occurred()) goto fail;
    }
    Py_DECREF(res);
    double *t = w->timing;
    return begin(c, k, t[0] + t[1] + t[2] + t[3]);
fail:
    Py_DECREF(res);
    return -1;
}

static int pause_order(Core *c, Py_ssize_t k) {
    Worker *w = &c->w[k];
    if (!w->active || isnan(w->seg_start)) return 0;
    if (write_posture(c, k, c->now) < 0) return -1;
    w->done_s += c->now - w->seg_start;
    w->seg_start = NAN;
    w->version++;
    return 0;
}

static int resume_order(Core *c, Py_ssize_t k) {
    Worker *w = &c->w[k];
    if (!w->active || !isnan(w->seg_start)) return 0;
    w->seg_start = c->now;
    w->version++;
    double left = w->work_s - w->done_s;
    return heap_push(c, c->now + (left > 0.0 ? left : 0.0), k, w->version);
}

/* --- precedence ----------------------------------------------------------------------------------- */

static int release(Core *c, Py_ssize_t i) {
    PyObject *r = PyObject_CallFunction(c->add, "n", i);
    if (r == NULL) return -1;
    Py_DECREF(r);
    return emit(c, c->kind_str[K_RELEASE], c->empty, c->area_id[i], c->ax[i], c->ay[i], ref(c->aties_f[i]),
                c->empty);
}

static int satisfy(Core *c, Py_ssize_t j) {
    if (--c->remaining[j] == 0) {
        c->blocked_left--;
        c->blocked_by_kind[c->akind[j]]--;
        return release(c, j);
    }
    return 0;
}

static int finish_area(Core *c, Py_ssize_t i) {
    c->done++;
    for (Py_ssize_t s = c->succ_start[i]; s < c->succ_start[i + 1]; s++)
        if (satisfy(c, c->succ[s]) < 0) return -1;
    Py_ssize_t g = c->agroup[i];
    if (g >= 0 && --c->group_members[g] == 0)
        for (Py_ssize_t s = c->waiters_start[g]; s < c->waiters_start[g + 1]; s++)
            if (satisfy(c, c->waiters[s]) < 0) return -1;
    return 0;
}

/* --- dispatch ------------------------------------------------------------------------------------- */

static void request_dispatch(Core *c) {
    if (!c->disp_pending && c->open) {
        c->disp_pending = 1;
        c->disp_t = c->now;
    }
}

static int no_work(Core *c, Py_ssize_t k) {
    Worker *w = &c->w[k];
    long blocked = 0;
    if (w->n_kinds < 0) {
        blocked = c->blocked_left;
    } else {
        for (Py_ssize_t j = 0; j < w->n_kinds; j++)
            if (w->kinds[j] >= 0) blocked += c->blocked_by_kind[w->kinds[j]];
    }
    int state = blocked > 0 ? S_WAITING : S_IDLE;
    if (set_state(c, k, state, -1) < 0) return -1;
    int ann = state == S_WAITING ? A_WAIT : A_IDLE;
    if (ann != w->announced) {
        w->announced = ann;
        return emit(c, c->kind_str[ann == A_WAIT ? K_WAIT : K_IDLE], c->wid[k], c->empty, w->x, w->y, ref(c->nan),
                    c->empty);
    }
    return 0;
}

static int assign(Core *c, Py_ssize_t k, Py_ssize_t i) {
    Worker *w = &c->w[k];
    w->is_free = 0;
    w->announced = A_NONE;
    /* (distance, path, length, walk time) from the planner and the sampler */
    PyObject *res = PyObject_CallFunction(c->walk, "nndd", k, i, w->x, w->y);
    if (res == NULL) return -1;
    PyObject *dist, *path;
    double length, walk_s;
    if (!PyTuple_Check(res)) {
        Py_DECREF(res);
        PyErr_SetString(PyExc_TypeError, "native core: walk() must return a tuple");
        return -1;
    }
    if (!PyArg_ParseTuple(res, "OOdd", &dist, &path, &length, &walk_s)) {
        Py_DECREF(res);
        return -1;
    }
    if (emit(c, c->kind_str[K_ASSIGN], c->wid[k], c->area_id[i], w->x, w->y, ref(dist), c->dispatch_name) < 0) {
        Py_DECREF(res);
        return -1;
    }
    if (!isfinite(length)) { /* no path: the callback raises the scheduler's error, after the assign event */
        Py_DECREF(res);
        PyObject *r = PyObject_CallFunction(c->unreachable, "nndd", k, i, w->x, w->y);
        Py_XDECREF(r);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_RuntimeError, "native core: unreachable() did not raise");
        return -1;
    }
    if (length > 1e-9 && (!PyTuple_Check(path) || PyTuple_GET_SIZE(path) < 2)) {
        Py_DECREF(res);
        PyErr_SetString(PyExc_TypeError, "native core: walk() must return a path tuple of at least 2 points");
        return -1;
    }
    w->order_area = i;
    w->order_start = c->now;
    int rc;
    if (length > 1e-9) {
        w->order = O_WALK;
        Py_XSETREF(w->path, ref(path));
        Py_DECREF(res);
        if (set_state(c, k, S_WALKING, i) < 0) return -1;
        if (emit(c, c->kind_str[K_DEPART], c->wid[k], c->area_id[i], w->x, w->y, PyFloat_FromDouble(length),
                 c->walk_label) < 0)
            return -1;
        rc = begin(c, k, walk_s);
    } else {
        Py_DECREF(res);
        w->order = O_TIE;
        if (set_state(c, k, S_WORKING, i) < 0) return -1;
        if (emit(c, c->kind_str[K_START], c->wid[k], c->area_id[i], w->x, w->y, ref(c->aties_f[i]), c->tool[k]) < 0)
            return -1;
        rc = begin_tie(c, k, i);
    }
    return rc;
}

static int dispatch(Core *c) {
    c->disp_pending = 0;
    if (!c->open) return 0;
    for (Py_ssize_t k = 0; k < c->nw; k++) {
        Worker *w = &c->w[k];
        if (!w->is_free || (w->state != S_IDLE && w->state != S_WAITING)) continue;
        PyObject *x = PyFloat_FromDouble(w->x), *y = PyFloat_FromDouble(w->y), *r;
        if (x == NULL || y == NULL) {
            Py_XDECREF(x);
            Py_XDECREF(y);
            return -1;
        }
        if (c->kinds_list == Py_None)
            r = PyObject_CallFunctionObjArgs(c->pick, x, y, NULL);
        else
            r = PyObject_CallFunctionObjArgs(c->pick, x, y, PyList_GET_ITEM(c->kinds_list, k), NULL);
        Py_DECREF(x);
        Py_DECREF(y);
        if (r == NULL) return -1;
        if (r == Py_None) {
            Py_DECREF(r);
            if (no_work(c, k) < 0) return -1;
            continue;
        }
        Py_ssize_t i = PyLong_AsSsize_t(r);
        Py_DECREF(r);
        if (i == -1 && PyErr_Occurred()) return -1;
        if (i < 0 || i >= c->n) {
            PyErr_Format(PyExc_IndexError, "native core: pick() returned area %zd of %zd", i, c->n);
            return -1;
        }
        if (assign(c, k, i) < 0) return -1;
    }
    return 0;
}

/* --- completions (Scheduler._report for "done") ------------------------------------------------- */

static int fmt3(double v, char **out) {
    *out = PyOS_double_to_string(v, 'f', 3, 0, NULL);
    return *out == NULL ? -1 : 0;
}

static int done(Core *c, Py_ssize_t k) {
    Worker *w = &c->w[k];
    Py_ssize_t i = w->order_area;
    if (w->order == O_WALK) {
        PyObject *path = w->path;
        w->path = NULL;
        PyObject *last = PyTuple_GET_ITEM(path, PyTuple_GET_SIZE(path) - 1);
        if (!PyTuple_Check(last) || PyTuple_GET_SIZE(last) != 2) {
            Py_DECREF(path);
            PyErr_SetString(PyExc_TypeError, "native core: a path point must be an (x, y) tuple");
            return -1;
        }
        double x = PyFloat_AsDouble(PyTuple_GET_ITEM(last, 0));
        double y = x == -1.0 && PyErr_Occurred() ? -1.0 : PyFloat_AsDouble(PyTuple_GET_ITEM(last, 1));
        if (PyErr_Occurred()) {
            Py_DECREF(path);
            return -1;
        }
        w->x = x;
        w->y = y;
        PyObject *items[4] = {ref(c->wid[k]), PyFloat_FromDouble(w->order_start), PyFloat_FromDouble(c->now), path};
        if (append(c->paths, record(c->t_path, 4, items)) < 0) return -1;
        if (emit(c, c->kind_str[K_ARRIVE], c->wid[k], c->area_id[i], w->x, w->y,
                 PyFloat_FromDouble(c->now - w->order_start), c->walk_label) < 0)
            return -1;
        w->order = O_TIE;
        w->order_start = c->now;
        if (set_state(c, k, S_WORKING, i) < 0) return -1;
        if (emit(c, c->kind_str[K_START], c->wid[k], c->area_id[i], w->x, w->y, ref(c->aties_f[i]), c->tool[k]) < 0)
            return -1;
        return begin_tie(c, k, i);
    }
    char *s[4] = {NULL, NULL, NULL, NULL};
    PyObject *detail = NULL;
    if (fmt3(w->timing[0], &s[0]) == 0 && fmt3(w->timing[1], &s[1]) == 0 && fmt3(w->timing[2], &s[2]) == 0 &&
        fmt3(w->timing[3], &s[3]) == 0)
        detail = PyUnicode_FromFormat("approach=%s;lower=%s;tie=%s;rise=%s", s[0], s[1], s[2], s[3]);
    for (int j = 0; j < 4; j++) PyMem_Free(s[j]);
    if (detail == NULL) return -1;
    int rc = emit(c, c->kind_str[K_FINISH], c->wid[k], c->area_id[i], w->x, w->y, ref(c->aties_f[i]), detail);
    Py_DECREF(detail);
    if (rc < 0) return -1;
    w->order = O_NONE;
    w->is_free = 1;
    if (finish_area(c, i) < 0) return -1;
    if (set_state(c, k, c->open ? S_IDLE : w->state, -1) < 0) return -1;
    if (c->open) request_dispatch(c);
    return 0;
}

/* SurrogateExecutor.advance up to `until` and the scheduler's handling of what it returns.
 * Returns 1 when completions were handled, 0 when none is due by `until`, -1 on error. */
static int advance(Core *c, double until, Py_ssize_t **due, Py_ssize_t *due_cap) {
    while (c->heap_n) {
        if (c->heap[0].t > until) return 0;
        if (valid(c, &c->heap[0])) break;
        heap_pop(c);
    }
    if (!c->heap_n) return 0;
    double t_done = c->heap[0].t;
    Py_ssize_t n_due = 0;
    while (c->heap_n && c->heap[0].t == t_done) {
        Entry e = c->heap[0];
        heap_pop(c);
        if (!valid(c, &e)) continue;
        c->w[e.w].active = 0;
        if (c->w[e.w].order == O_TIE && write_posture(c, e.w, t_done) < 0) return -1;
        if (n_due == *due_cap) {
            *due_cap *= 2;
            Py_ssize_t *d = PyMem_Realloc(*due, (size_t)*due_cap * sizeof(Py_ssize_t));
            if (d == NULL) {
                PyErr_NoMemory();
                return -1;
            }
            *due = d;
        }
        (*due)[n_due++] = e.w;
    }
    for (Py_ssize_t j = 0; j < n_due; j++) {
        if (t_done > c->now) c->now = t_done;
        if (done(c, (*due)[j]) < 0) return -1;
    }
    c->now = t_done;
    return n_due > 0;
}

/* --- calendar ------------------------------------------------------------------------------------- */

static int next_calendar(Core *c) {
    PyObject *item = PyIter_Next(c->transitions);
    if (item == NULL) return PyErr_Occurred() ? -1 : 0;
    double t;
    PyObject *kind;
    if (!PyTuple_Check(item)) {
        Py_DECREF(item);
        PyErr_SetString(PyExc_TypeError, "native core: calendar transitions are (time, kind) tuples");
        return -1;
    }
    if (!PyArg_ParseTuple(item, "dO", &t, &kind)) {
        Py_DECREF(item);
        return -1;
    }
    Py_XSETREF(c->cal_kind, ref(kind));
    Py_DECREF(item);
    c->cal_t = t;
    c->cal_pending = 1;
    return 0;
}

/* Scheduler._calendar_event: counters of running shifts and breaks, not toggles, so boundaries at one
 * instant (a break ending as its shift ends, adjacent breaks) give the right state in any order. */
static int calendar_event(Core *c) {
    PyObject *kind = c->cal_kind;
    c->cal_kind = NULL;
    c->cal_pending = 0;
    int rc = emit(c, kind, c->empty, c->empty, NAN, NAN, ref(c->nan), c->empty);
    if (PyUnicode_Check(kind)) {
        if (PyUnicode_CompareWithASCIIString(kind, "shift_start") == 0) c->shifts_on++;
        else if (PyUnicode_CompareWithASCIIString(kind, "shift_end") == 0) c->shifts_on--;
        else if (PyUnicode_CompareWithASCIIString(kind, "break_start") == 0) c->breaks_on++;
        else if (PyUnicode_CompareWithASCIIString(kind, "break_end") == 0) c->breaks_on--;
    }
    Py_DECREF(kind);
    if (rc < 0) return -1;
    int is_open = c->shifts_on > 0 && c->breaks_on == 0;
    if (!is_open) {
        c->open = 0;
        int label = c->shifts_on > 0 ? S_BREAK : S_OFF;
        for (Py_ssize_t k = 0; k < c->nw; k++) {
            Worker *w = &c->w[k];
            if (w->order != O_NONE && !w->paused) {
                if (pause_order(c, k) < 0) return -1;
                w->paused = 1;
            }
            if (set_state(c, k, label, w->order != O_NONE ? w->area : -1) < 0) return -1;
        }
    } else if (!c->open) {
        c->open = 1;
        for (Py_ssize_t k = 0; k < c->nw; k++) {
            Worker *w = &c->w[k];
            if (w->order != O_NONE) {
                if (w->paused) {
                    if (resume_order(c, k) < 0) return -1;
                    w->paused = 0;
                }
                if (set_state(c, k, w->order == O_WALK ? S_WALKING : S_WORKING, w->area) < 0) return -1;
            } else if (set_state(c, k, S_IDLE, -1) < 0) {
                return -1;
            }
        }
        request_dispatch(c);
    }
    return next_calendar(c);
}

/* --- set-up --------------------------------------------------------------------------------------- */

static PyObject *item(PyObject *cfg, const char *key) {
    PyObject *v = PyDict_GetItemString(cfg, key);
    if (v == NULL) PyErr_Format(PyExc_KeyError, "native core: missing '%s'", key);
    return v;
}

static PyObject *list_item(PyObject *cfg, const char *key, Py_ssize_t n) {
    PyObject *v = item(cfg, key);
    if (v == NULL) return NULL;
    if (!PyList_Check(v) || (n >= 0 && PyList_GET_SIZE(v) != n)) {
        PyErr_Format(PyExc_ValueError, "native core: '%s' must be a list of %zd", key, n);
        return NULL;
    }
    return v;
}

static int doubles(PyObject *cfg, const char *key, Py_ssize_t n, double **out) {
    PyObject *v = list_item(cfg, key, n);
    if (v == NULL) return -1;
    *out = PyMem_Calloc((size_t)(n ? n : 1), sizeof(double));
    if (*out == NULL) return (PyErr_NoMemory(), -1);
    for (Py_ssize_t i = 0; i < n; i++)
        if (((*out)[i] = PyFloat_AsDouble(PyList_GET_ITEM(v, i))) == -1.0 && PyErr_Occurred()) return -1;
    return 0;
}

/* An index in [lo, hi) from a Python int; -1 with an exception set otherwise. */
static int index_of(PyObject *o, const char *key, Py_ssize_t lo, Py_ssize_t hi, Py_ssize_t *out) {
    Py_ssize_t v = PyLong_AsSsize_t(o);
    if (v == -1 && PyErr_Occurred()) return -1;
    if (v < lo || v >= hi) {
        PyErr_Format(PyExc_ValueError, "native core: '%s' index %zd is not in [%zd, %zd)", key, v, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

static int indices(PyObject *cfg, const char *key, Py_ssize_t n, Py_ssize_t lo, Py_ssize_t hi, Py_ssize_t **out) {
    PyObject *v = list_item(cfg, key, n);
    if (v == NULL) return -1;
    *out = PyMem_Calloc((size_t)(n ? n : 1), sizeof(Py_ssize_t));
    if (*out == NULL) return (PyErr_NoMemory(), -1);
    for (Py_ssize_t i = 0; i < n; i++)
        if (index_of(PyList_GET_ITEM(v, i), key, lo, hi, &(*out)[i]) < 0) return -1;
    return 0;
}

/* A list of n lists of indices in [0, hi) as CSR arrays (start has n + 1 entries). */
static int csr(PyObject *cfg, const char *key, Py_ssize_t n, Py_ssize_t hi, Py_ssize_t **start, Py_ssize_t **flat) {
    PyObject *v = list_item(cfg, key, n);
    if (v == NULL) return -1;
    Py_ssize_t total = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *row = PyList_GET_ITEM(v, i);
        if (!PyList_Check(row)) return (PyErr_Format(PyExc_ValueError, "native core: '%s' rows are lists", key), -1);
        total += PyList_GET_SIZE(row);
    }
    *start = PyMem_Calloc((size_t)n + 1, sizeof(Py_ssize_t));
    *flat = PyMem_Calloc((size_t)(total ? total : 1), sizeof(Py_ssize_t));
    if (*start == NULL || *flat == NULL) return (PyErr_NoMemory(), -1);
    Py_ssize_t p = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *row = PyList_GET_ITEM(v, i);
        (*start)[i] = p;
        for (Py_ssize_t j = 0; j < PyList_GET_SIZE(row); j++)
            if (index_of(PyList_GET_ITEM(row, j), key, 0, hi, &(*flat)[p++]) < 0) return -1;
    }
    (*start)[n] = p;
    return 0;
}

static int longs(PyObject *cfg, const char *key, Py_ssize_t n, long lo, long **out) {
    PyObject *v = list_item(cfg, key, n);
    if (v == NULL) return -1;
    *out = PyMem_Calloc((size_t)(n ? n : 1), sizeof(long));
    if (*out == NULL) return (PyErr_NoMemory(), -1);
    for (Py_ssize_t i = 0; i < n; i++) {
        long x = PyLong_AsLong(PyList_GET_ITEM(v, i));
        if (x == -1 && PyErr_Occurred()) return -1;
        if (x < lo) return (PyErr_Format(PyExc_ValueError, "native core: '%s' value %ld < %ld", key, x, lo), -1);
        (*out)[i] = x;
    }
    return 0;
}

/* A NamedTuple type with `n` fields. */
static int record_type(PyObject *o, const char *name, Py_ssize_t n) {
    if (!PyType_Check(o) || !PyType_IsSubtype((PyTypeObject *)o, &PyTuple_Type)) {
        PyErr_Format(PyExc_TypeError, "native core: '%s' must be a NamedTuple type", name);
        return -1;
    }
    PyObject *f = PyObject_GetAttrString(o, "_fields");
    int ok = f != NULL && PyTuple_Check(f) && PyTuple_GET_SIZE(f) == n;
    Py_XDECREF(f);
    if (!ok) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "native core: '%s' must have %zd fields", name, n);
        return -1;
    }
    return 0;
}

static int setup(Core *c, PyObject *cfg) {
    PyObject *ids = list_item(cfg, "area_ids", -1);
    if (ids == NULL) return -1;
    Py_ssize_t n = c->n = PyList_GET_SIZE(ids);
    c->area_id = PyMem_Calloc((size_t)(n ? n : 1), sizeof(PyObject *));
    c->aties_f = PyMem_Calloc((size_t)(n ? n : 1), sizeof(PyObject *));
    if (c->area_id == NULL || c->aties_f == NULL) return (PyErr_NoMemory(), -1);
    PyObject *ties = list_item(cfg, "area_ties", n);
    if (ties == NULL) return -1;
    for (Py_ssize_t i = 0; i < n; i++) {
        c->area_id[i] = PyList_GET_ITEM(ids, i); /* borrowed: cfg outlives the run */
        if (!PyUnicode_Check(c->area_id[i])) return (PyErr_SetString(PyExc_TypeError, "native core: area ids are str"), -1);
        c->aties_f[i] = PyNumber_Float(PyList_GET_ITEM(ties, i));
        if (c->aties_f[i] == NULL) return -1;
    }
    PyObject *kinds = item(cfg, "n_area_kinds");
    if (kinds == NULL) return -1;
    c->n_kinds = PyLong_AsSsize_t(kinds);
    if (c->n_kinds < 0) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "native core: n_area_kinds must be >= 0");
        return -1;
    }
    PyObject *members = list_item(cfg, "group_members", -1);
    if (members == NULL) return -1;
    Py_ssize_t ng = PyList_GET_SIZE(members);
    if (doubles(cfg, "area_x", n, &c->ax) < 0 || doubles(cfg, "area_y", n, &c->ay) < 0 ||
        doubles(cfg, "area_height", n, &c->aheight) < 0 || indices(cfg, "area_kind", n, 0, c->n_kinds, &c->akind) < 0 ||
        indices(cfg, "area_group", n, -1, ng, &c->agroup) < 0 || longs(cfg, "remaining", n, 0, &c->remaining) < 0 ||
        csr(cfg, "successors", n, n, &c->succ_start, &c->succ) < 0 ||
        longs(cfg, "group_members", ng, 0, &c->group_members) < 0 ||
        csr(cfg, "group_waiters", ng, n, &c->waiters_start, &c->waiters) < 0)
        return -1;
    c->blocked_by_kind = PyMem_Calloc((size_t)(c->n_kinds ? c->n_kinds : 1), sizeof(long));
    if (c->blocked_by_kind == NULL) return (PyErr_NoMemory(), -1);
    for (Py_ssize_t i = 0; i < n; i++)
        if (c->remaining[i] > 0) {
            c->blocked_left++;
            c->blocked_by_kind[c->akind[i]]++;
        }
    /* workers */
    PyObject *wids = list_item(cfg, "worker_ids", -1);
    if (wids == NULL) return -1;
    Py_ssize_t nw = c->nw = PyList_GET_SIZE(wids);
    PyObject *tools = list_item(cfg, "worker_tools", nw), *robots = list_item(cfg, "worker_robot", nw),
             *wk = list_item(cfg, "worker_kinds", nw), *entrance = item(cfg, "entrance");
    if (tools == NULL || robots == NULL || wk == NULL || entrance == NULL) return -1;
    double ex, ey;
    if (!PyTuple_Check(entrance))
        return (PyErr_SetString(PyExc_TypeError, "native core: entrance is an (x, y) tuple"), -1);
    if (!PyArg_ParseTuple(entrance, "dd", &ex, &ey)) return -1;
    c->w = PyMem_Calloc((size_t)(nw ? nw : 1), sizeof(Worker));
    c->wid = PyMem_Calloc((size_t)(nw ? nw : 1), sizeof(PyObject *));
    c->tool = PyMem_Calloc((size_t)(nw ? nw : 1), sizeof(PyObject *));
    if (c->w == NULL || c->wid == NULL || c->tool == NULL) return (PyErr_NoMemory(), -1);
    for (Py_ssize_t k = 0; k < nw; k++) {
        Worker *w = &c->w[k];
        c->wid[k] = PyList_GET_ITEM(wids, k);
        c->tool[k] = PyList_GET_ITEM(tools, k);
        if (!PyUnicode_Check(c->wid[k]) || !PyUnicode_Check(c->tool[k]))
            return (PyErr_SetString(PyExc_TypeError, "native core: worker ids and tool names are str"), -1);
        w->x = ex;
        w->y = ey;
        w->state = S_OFF;
        w->area = -1;
        w->order_area = -1;
        w->is_free = 1;
        w->seg_start = NAN;
        if ((w->robot = PyObject_IsTrue(PyList_GET_ITEM(robots, k))) < 0) return -1;
        PyObject *ks = PyList_GET_ITEM(wk, k);
        if (ks == Py_None) {
            w->n_kinds = -1;
        } else {
            if (!PyList_Check(ks)) return (PyErr_SetString(PyExc_ValueError, "native core: worker_kinds rows"), -1);
            w->n_kinds = PyList_GET_SIZE(ks);
            w->kinds = PyMem_Calloc((size_t)(w->n_kinds ? w->n_kinds : 1), sizeof(Py_ssize_t));
            if (w->kinds == NULL) return (PyErr_NoMemory(), -1);
            for (Py_ssize_t j = 0; j < w->n_kinds; j++) /* -1: a kind no area has */
                if (index_of(PyList_GET_ITEM(ks, j), "worker_kinds", -1, c->n_kinds, &w->kinds[j]) < 0) return -1;
        }
    }
    /* callbacks, sinks, record types, strings (all borrowed from cfg, but the iterator) */
    const char *objs[] = {"add", "pick", "pick_kinds", "walk", "unreachable", "tie", "transitions", "events",
                          "intervals", "paths", "postures", "Event", "StateInterval", "PathRecord",
                          "PostureExposure", "dispatch_name", "walk_label", "nan"};
    enum { N_OBJS = sizeof(objs) / sizeof(objs[0]) };
    PyObject *o[N_OBJS];
    for (int j = 0; j < N_OBJS; j++)
        if ((o[j] = item(cfg, objs[j])) == NULL) return -1;
    c->add = o[0];
    c->pick = o[1];
    c->kinds_list = o[2];
    c->walk = o[3];
    c->unreachable = o[4];
    c->tie = o[5];
    if ((c->transitions = PyObject_GetIter(o[6])) == NULL) return -1;
    c->events = o[7];
    c->intervals = o[8];
    c->paths = o[9];
    c->postures = o[10];
    const Py_ssize_t fields[4] = {9, 5, 4, 8};
    for (int j = 0; j < 4; j++)
        if (record_type(o[11 + j], objs[11 + j], fields[j]) < 0) return -1;
    c->t_event = (PyTypeObject *)o[11];
    c->t_interval = (PyTypeObject *)o[12];
    c->t_path = (PyTypeObject *)o[13];
    c->t_posture = (PyTypeObject *)o[14];
    c->dispatch_name = o[15];
    c->walk_label = o[16];
    c->nan = o[17];
    if (!PyUnicode_Check(c->dispatch_name) || !PyUnicode_Check(c->walk_label) || !PyFloat_Check(c->nan))
        return (PyErr_SetString(PyExc_TypeError, "native core: dispatch_name, walk_label are str, nan a float"), -1);
    if (!PyList_Check(c->intervals) || !PyList_Check(c->paths) || !PyList_Check(c->postures))
        return (PyErr_SetString(PyExc_TypeError, "native core: intervals, paths, postures must be lists"), -1);
    if (c->kinds_list != Py_None && (!PyList_Check(c->kinds_list) || PyList_GET_SIZE(c->kinds_list) != nw))
        return (PyErr_SetString(PyExc_ValueError, "native core: pick_kinds must be None or a list per worker"), -1);
    if (!PyList_CheckExact(c->events) && (c->events_append = PyObject_GetAttrString(c->events, "append")) == NULL)
        return -1;
    PyObject *first = item(cfg, "first_seq");
    if (first == NULL) return -1;
    if ((c->n_events = PyLong_AsLongLong(first)) == -1 && PyErr_Occurred()) return -1;
    if ((c->empty = PyUnicode_FromString("")) == NULL) return -1;
    for (int j = 0; j < N_STATES; j++)
        if ((c->state_str[j] = PyUnicode_InternFromString(STATE_NAMES[j])) == NULL) return -1;
    for (int j = 0; j < N_KINDS; j++)
        if ((c->kind_str[j] = PyUnicode_InternFromString(KIND_NAMES[j])) == NULL) return -1;
    return 0;
}

static void teardown(Core *c) {
    for (Py_ssize_t i = 0; c->aties_f != NULL && i < c->n; i++) Py_XDECREF(c->aties_f[i]);
    for (Py_ssize_t k = 0; c->w != NULL && k < c->nw; k++) {
        Py_XDECREF(c->w[k].path);
        PyMem_Free(c->w[k].kinds);
    }
    void *bufs[] = {c->area_id, c->aties_f, c->ax, c->ay, c->aheight, c->akind, c->agroup, c->remaining,
                    c->succ_start, c->succ, c->group_members, c->waiters_start, c->waiters, c->blocked_by_kind,
                    c->w, c->wid, c->tool, c->heap};
    for (size_t j = 0; j < sizeof(bufs) / sizeof(bufs[0]); j++) PyMem_Free(bufs[j]);
    Py_XDECREF(c->cal_kind);
    Py_XDECREF(c->transitions);
    Py_XDECREF(c->events_append);
    Py_XDECREF(c->empty);
    for (int j = 0; j < N_STATES; j++) Py_XDECREF(c->state_str[j]);
    for (int j = 0; j < N_KINDS; j++) Py_XDECREF(c->kind_str[j]);
}

/* --- the run -------------------------------------------------------------------------------------- */

static int run_loop(Core *c) {
    for (Py_ssize_t i = 0; i < c->n; i++)
        if (c->remaining[i] == 0 && release(c, i) < 0) return -1;
    if (next_calendar(c) < 0) return -1;
    Py_ssize_t due_cap = 16;
    Py_ssize_t *due = PyMem_Malloc((size_t)due_cap * sizeof(Py_ssize_t));
    if (due == NULL) return (PyErr_NoMemory(), -1);
    int rc = 0;
    while (c->done < c->n) {
        /* the earlier own event by (time, priority): a calendar boundary before a dispatch */
        int own = -1; /* 0: calendar, 1: dispatch */
        if (c->cal_pending) own = 0;
        if (c->disp_pending && (own < 0 || c->disp_t < c->cal_t)) own = 1;
        double t_next = own < 0 ? INFINITY : own == 0 ? c->cal_t : c->disp_t;
        double t_ex = c->heap_n ? c->heap[0].t : INFINITY;
        if (t_ex <= t_next) {
            int got = advance(c, t_next, &due, &due_cap);
            if (got < 0) goto fail;
            if (got > 0) continue;
        }
        if (own < 0) {
            rc = 1; /* the calendar ended with work left */
            break;
        }
        if (own == 0) {
            c->now = c->cal_t;
            if (calendar_event(c) < 0) goto fail;
        } else {
            c->now = c->disp_t;
            if (dispatch(c) < 0) goto fail;
        }
    }
    PyMem_Free(due);
    if (rc == 0)
        for (Py_ssize_t k = 0; k < c->nw; k++)
            if (set_state(c, k, S_OFF, -1) < 0) return -1;
    return rc;
fail:
    PyMem_Free(due);
    return -1;
}

static PyObject *des_run(PyObject *self, PyObject *cfg) {
    (void)self;
    if (!PyDict_Check(cfg)) {
        PyErr_SetString(PyExc_TypeError, "run(cfg): cfg must be a dict (see site_abs/native_core.py)");
        return NULL;
    }
    Core c;
    memset(&c, 0, sizeof c);
    PyObject *out = NULL;
    if (setup(&c, cfg) == 0) {
        int rc = run_loop(&c);
        if (rc >= 0 && !PyErr_Occurred())
            out = Py_BuildValue("(OdlL)", rc == 0 ? Py_True : Py_False, c.now, (long)(c.n - c.done), c.n_events);
    }
    teardown(&c);
    return out;
}

static PyMethodDef methods[] = {
    {"run", des_run, METH_O,
     "run(cfg) -> (finished, now, areas_left, next_seq): one surrogate run; see site_abs/native_core.py for cfg."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "site_abs._des",
                                    "Compiled event core of surrogate runs (see site_abs/native_core.py).", -1,
                                    methods};

PyMODINIT_FUNC PyInit__des(void) { return PyModule_Create(&module); }
