/* Native per-step kernel of the site world and the one implementation of the worker observation.
 *
 * `features(...)` computes observation rows (rebar-tying paper, Table 1) for N workers of any model;
 * workers/observation.py calls it for the skill env, clips and the world alike. `World` holds the
 * buffers of one SiteWorld (MjData arrays and the world's own state arrays, all numpy, never
 * reallocated) and does the per-step work in one call each: action -> ctrl, then after mj_step the
 * hands-in-area test, progress, task reward terms (Eq. 2-4), fall checks and the observations (the
 * same features_row as `features`). Python keeps the rare paths (areas finishing, contact events).
 * `SkillStep` does the same for one training env (workers/skill_env.py).
 *
 * Only the buffer protocol is used (no numpy headers). Arithmetic follows the numpy code it replaced
 * operation by operation, in float64, rounded once when an observation is written as float32.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <pthread.h>
#include <mujoco/mujoco.h>

#define NJ 28                      /* hinge joints per worker */
#define NQ (7 + NJ)                /* qpos entries per worker */
#define NV (6 + NJ)                /* qvel entries per worker */
#define TASK_DIM 6
#define OBS_DIM (TASK_DIM + 13 + 2 * NJ + 12)
#define NEE 4                      /* end effectors: hand_l, hand_r, foot_l, foot_r */

/* ---------------------------------------------------------------- buffers */

/* Acquire a C-contiguous buffer of `kind` ('d' float64, 'f' float32, 'q' int64, '?' bool) with at
 * least `min_len` items; kind 'F' accepts float32 or float64. Returns 0 on success. */
static int get_buf(PyObject *obj, Py_buffer *view, char kind, Py_ssize_t min_len, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) {
        PyErr_Format(PyExc_TypeError, "kernel: %s must be a C-contiguous%s buffer", name, writable ? " writable" : "");
        return -1;
    }
    const char *f = view->format ? view->format : "B";
    if (*f == '<' || *f == '=' || *f == '@') f++;
    int ok;
    switch (kind) {
    case 'd': ok = (*f == 'd' && view->itemsize == 8); break;
    case 'F': ok = ((*f == 'd' && view->itemsize == 8) || (*f == 'f' && view->itemsize == 4)); break;
    case 'q': ok = ((*f == 'q' || *f == 'l') && view->itemsize == 8); break;
    case '?': ok = (*f == '?' && view->itemsize == 1); break;
    default: ok = 0;
    }
    Py_ssize_t len = view->itemsize ? view->len / view->itemsize : 0;
    if (!ok || len < min_len) {
        PyErr_Format(PyExc_TypeError, "kernel: %s has format '%s' and %zd items; expected kind '%c' and >= %zd items",
                     name, view->format ? view->format : "B", len, kind, min_len);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static Py_ssize_t buf_len(const Py_buffer *v) { return v->len / v->itemsize; }

/* Every index in idx[0..n) lies in [0, limit). */
static int check_index(const long long *idx, Py_ssize_t n, Py_ssize_t limit, const char *name) {
    for (Py_ssize_t k = 0; k < n; k++) {
        if (idx[k] < 0 || idx[k] >= limit) {
            PyErr_Format(PyExc_IndexError, "kernel: %s[%zd] = %lld out of range [0, %zd)", name, k, idx[k], limit);
            return -1;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- observation */

typedef struct {
    const double *xpos, *xmat, *qpos, *qvel, *site; /* MjData arrays */
} State;

/* One worker's observation row [task, motion] in float64; the task scalars (3-5) are set to 0.
 * `target` (3,) world tie point or NULL (columns 0-2 become 0). */
static void features_row(const State *s, long long root, const long long *qpi, const long long *qvi,
                         const long long *ee, const double *target, double *o) {
    const double *R = s->xmat + 9 * root, *p = s->xpos + 3 * root;
    double yaw = atan2(R[3], R[0]);
    double c = cos(yaw), sn = sin(yaw);
    /* Row vectors times H express world vectors in the heading frame (v @ H == H^T v). */
    const double H[3][3] = {{c, -sn, 0.0}, {sn, c, 0.0}, {0.0, 0.0, 1.0}};
    double v[9][3];
    for (int k = 0; k < 3; k++) {
        v[0][k] = R[3 * k];     /* root x axis */
        v[1][k] = R[3 * k + 2]; /* root z axis */
        v[2][k] = s->qvel[qvi[k]];
    }
    double w0 = s->qvel[qvi[3]], w1 = s->qvel[qvi[4]], w2 = s->qvel[qvi[5]];
    for (int k = 0; k < 3; k++) /* the free joint's angular velocity is local */
        v[3][k] = R[3 * k] * w0 + R[3 * k + 1] * w1 + R[3 * k + 2] * w2;
    for (int k = 0; k < 3; k++) v[4][k] = target ? target[k] - p[k] : 0.0;
    for (int e = 0; e < NEE; e++) {
        const double *q = s->site + 3 * ee[e];
        for (int k = 0; k < 3; k++) v[5 + e][k] = q[k] - p[k];
    }
    double rel[9][3];
    for (int r = 0; r < 9; r++)
        for (int k = 0; k < 3; k++) rel[r][k] = v[r][0] * H[0][k] + v[r][1] * H[1][k] + v[r][2] * H[2][k];
    for (int k = 0; k < 3; k++) o[k] = rel[4][k];
    o[3] = o[4] = o[5] = 0.0;
    o[TASK_DIM] = p[2];
    for (int r = 0; r < 4; r++)
        for (int k = 0; k < 3; k++) o[TASK_DIM + 1 + 3 * r + k] = rel[r][k];
    for (int j = 0; j < NJ; j++) o[TASK_DIM + 13 + j] = s->qpos[qpi[7 + j]];
    for (int j = 0; j < NJ; j++) o[TASK_DIM + 13 + NJ + j] = s->qvel[qvi[6 + j]];
    for (int r = 0; r < NEE; r++)
        for (int k = 0; k < 3; k++) o[TASK_DIM + 13 + 2 * NJ + 3 * r + k] = rel[5 + r][k];
}

static void store_row(const double *row, void *out, int is_f32, Py_ssize_t i) {
    if (is_f32) {
        float *f = (float *)out + i * OBS_DIM;
        for (int k = 0; k < OBS_DIM; k++) f[k] = (float)row[k];
    } else {
        memcpy((double *)out + i * OBS_DIM, row, sizeof(double) * OBS_DIM);
    }
}

/* features(xpos, xmat, qpos, qvel, site_xpos, roots, qpos_idx, qvel_idx, ee_idx, targets|None, out) */
static PyObject *py_features(PyObject *self, PyObject *args) {
    PyObject *o[11];
    if (!PyArg_UnpackTuple(args, "features", 11, 11, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6], &o[7],
                           &o[8], &o[9], &o[10]))
        return NULL;
    static const char *names[11] = {"xpos", "xmat", "qpos", "qvel", "site_xpos", "roots", "qpos_idx",
                                    "qvel_idx", "ee_idx", "targets", "out"};
    static const char kinds[11] = {'d', 'd', 'd', 'd', 'd', 'q', 'q', 'q', 'q', 'd', 'F'};
    Py_buffer b[11];
    int got = 0, has_targets = o[9] != Py_None;
    PyObject *result = NULL;
    for (; got < 11; got++) {
        if (got == 9 && !has_targets) { b[9].buf = NULL; continue; }
        if (get_buf(o[got], &b[got], kinds[got], 0, got == 10, names[got]) < 0) goto done;
    }
    Py_ssize_t n = buf_len(&b[5]);
    if (buf_len(&b[6]) != n * NQ || buf_len(&b[7]) != n * NV || buf_len(&b[8]) != n * NEE ||
        buf_len(&b[10]) != n * OBS_DIM || (has_targets && buf_len(&b[9]) != n * 3)) {
        PyErr_Format(PyExc_ValueError, "features: shapes do not match %zd workers", n);
        goto done;
    }
    const long long *roots = b[5].buf, *qpi = b[6].buf, *qvi = b[7].buf, *ee = b[8].buf;
    Py_ssize_t nbody = buf_len(&b[0]) / 3;
    if (buf_len(&b[1]) != nbody * 9) { PyErr_SetString(PyExc_ValueError, "features: xmat/xpos mismatch"); goto done; }
    if (check_index(roots, n, nbody, "roots") || check_index(qpi, n * NQ, buf_len(&b[2]), "qpos_idx") ||
        check_index(qvi, n * NV, buf_len(&b[3]), "qvel_idx") || check_index(ee, n * NEE, buf_len(&b[4]) / 3, "ee_idx"))
        goto done;
    State s = {b[0].buf, b[1].buf, b[2].buf, b[3].buf, b[4].buf};
    const double *targets = has_targets ? b[9].buf : NULL;
    int is_f32 = b[10].itemsize == 4;
    double row[OBS_DIM];
    for (Py_ssize_t i = 0; i < n; i++) {
        features_row(&s, roots[i], qpi + NQ * i, qvi + NV * i, ee + NEE * i, targets ? targets + 3 * i : NULL, row);
        store_row(row, b[10].buf, is_f32, i);
    }
    result = Py_None;
    Py_INCREF(result);
done:
    for (int k = 0; k < got; k++)
        if (k != 9 || has_targets) PyBuffer_Release(&b[k]);
    return result;
}

/* ---------------------------------------------------------------- world */

enum {
    /* MjData */ B_XPOS, B_XMAT, B_QPOS, B_QVEL, B_SITE, B_CTRL,
    /* addresses */ B_ROOTS, B_QPOS_IDX, B_QVEL_IDX, B_EE, B_CTRL_ADR, B_TASK_SITES, B_MID, B_HALF,
    /* state */ B_ACTION, B_W_CENTER, B_W_HALF, B_W_ROT, B_ASSIGNED, B_HAS_AREA, B_ASSIGN_T, B_INV_PHASE,
    B_PROGRESS, B_FINISHED, B_OPEN, B_DONE, B_ALIVE, B_FALLEN, B_FALLEN_NOW, B_GEOM_CODE, B_WORK_S,
    B_IN_AREA, NB
};
static const char *B_NAMES[NB] = {
    "xpos", "xmat", "qpos", "qvel", "site_xpos", "ctrl",
    "roots", "qpos_idx", "qvel_idx", "ee_idx", "ctrl_adr", "task_sites", "mid", "half",
    "action", "w_center", "w_half", "w_rot", "assigned", "has_area", "assign_t", "inv_phase",
    "progress", "finished", "open", "done", "alive", "fallen", "fallen_now", "geom_code", "work_s",
    "in_area"};
static const char B_KINDS[NB] = {
    'd', 'd', 'd', 'd', 'd', 'd',
    'q', 'q', 'q', 'q', 'q', 'q', 'd', 'd',
    'd', 'd', 'd', 'd', 'q', '?', 'd', 'd',
    'd', '?', 'd', 'd', '?', '?', '?', 'q', 'd',
    '?'};
static const char B_WRITE[NB] = {0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0,
                                 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0, 1, 1, 0, 0, 1};

typedef struct {
    PyObject_HEAD
    Py_buffer b[NB];
    int nheld;
    Py_ssize_t n, m, ngeom;
    double dt, neg_a[5], term_w[15], w_task, fall_height, unstable_qvel;
    int terminate;
    PyObject *k_area, *k_progress, *k_in_area, *k_terms, *k_events, *k_root, *k_hands, *k_prec, *k_done, *k_kind, *v_fell;
} World;

#define D(w, k) ((double *)(w)->b[k].buf)
#define L(w, k) ((long long *)(w)->b[k].buf)
#define U8(w, k) ((unsigned char *)(w)->b[k].buf)

static void World_dealloc(World *w) {
    for (int k = 0; k < w->nheld; k++) PyBuffer_Release(&w->b[k]);
    Py_XDECREF(w->k_area); Py_XDECREF(w->k_progress); Py_XDECREF(w->k_in_area); Py_XDECREF(w->k_terms);
    Py_XDECREF(w->k_events); Py_XDECREF(w->k_root); Py_XDECREF(w->k_hands); Py_XDECREF(w->k_prec); Py_XDECREF(w->k_done);
    Py_XDECREF(w->k_kind); Py_XDECREF(w->v_fell);
    Py_TYPE(w)->tp_free((PyObject *)w);
}

static int get_double(PyObject *d, const char *key, double *out) {
    PyObject *v = PyDict_GetItemString(d, key);
    if (!v) { PyErr_Format(PyExc_KeyError, "World: missing parameter %s", key); return -1; }
    *out = PyFloat_AsDouble(v);
    return (*out == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

static int get_doubles(PyObject *d, const char *key, double *out, Py_ssize_t count) {
    PyObject *v = PyDict_GetItemString(d, key);
    if (!v) { PyErr_Format(PyExc_KeyError, "World: missing parameter %s", key); return -1; }
    Py_buffer view;
    if (get_buf(v, &view, 'd', count, 0, key) < 0) return -1;
    memcpy(out, view.buf, sizeof(double) * count);
    PyBuffer_Release(&view);
    return 0;
}

/* World(arrays: dict[str, ndarray], params: dict[str, float | ndarray]) */
static int World_init(World *w, PyObject *args, PyObject *kw) {
    PyObject *arrays, *params;
    if (!PyArg_ParseTuple(args, "O!O!", &PyDict_Type, &arrays, &PyDict_Type, &params)) return -1;
    if (w->nheld) { PyErr_SetString(PyExc_RuntimeError, "World: already initialised"); return -1; }
    for (int k = 0; k < NB; k++) {
        PyObject *a = PyDict_GetItemString(arrays, B_NAMES[k]);
        if (!a) { PyErr_Format(PyExc_KeyError, "World: missing array %s", B_NAMES[k]); return -1; }
        if (get_buf(a, &w->b[k], B_KINDS[k], 0, B_WRITE[k], B_NAMES[k]) < 0) return -1;
        w->nheld = k + 1;
    }
    Py_ssize_t n = buf_len(&w->b[B_ROOTS]), m = buf_len(&w->b[B_WORK_S]);
    w->n = n, w->m = m, w->ngeom = buf_len(&w->b[B_GEOM_CODE]);
    Py_ssize_t nbody = buf_len(&w->b[B_XPOS]) / 3, nsite = buf_len(&w->b[B_SITE]) / 3;
    struct { int k; Py_ssize_t len; } shapes[] = {
        {B_XMAT, nbody * 9}, {B_QPOS_IDX, n * NQ}, {B_QVEL_IDX, n * NV}, {B_EE, n * NEE}, {B_CTRL_ADR, n * NJ},
        {B_TASK_SITES, n * 3}, {B_MID, NJ}, {B_HALF, NJ}, {B_ACTION, n * NJ}, {B_W_CENTER, n * 3},
        {B_W_HALF, n * 3}, {B_W_ROT, n * 9}, {B_ASSIGNED, n}, {B_HAS_AREA, n}, {B_ASSIGN_T, n},
        {B_INV_PHASE, n}, {B_PROGRESS, m + 1}, {B_FINISHED, m + 1}, {B_OPEN, n}, {B_DONE, n}, {B_ALIVE, n},
        {B_FALLEN, n}, {B_FALLEN_NOW, n}, {B_IN_AREA, n}};
    for (size_t s = 0; s < sizeof(shapes) / sizeof(shapes[0]); s++) {
        if (buf_len(&w->b[shapes[s].k]) != shapes[s].len) {
            PyErr_Format(PyExc_ValueError, "World: %s has %zd items, expected %zd", B_NAMES[shapes[s].k],
                         buf_len(&w->b[shapes[s].k]), shapes[s].len);
            return -1;
        }
    }
    if (check_index(L(w, B_ROOTS), n, nbody, "roots") ||
        check_index(L(w, B_QPOS_IDX), n * NQ, buf_len(&w->b[B_QPOS]), "qpos_idx") ||
        check_index(L(w, B_QVEL_IDX), n * NV, buf_len(&w->b[B_QVEL]), "qvel_idx") ||
        check_index(L(w, B_EE), n * NEE, nsite, "ee_idx") || check_index(L(w, B_TASK_SITES), n * 3, nsite, "task_sites") ||
        check_index(L(w, B_CTRL_ADR), n * NJ, buf_len(&w->b[B_CTRL]), "ctrl_adr"))
        return -1;
    double terminate;
    if (get_double(params, "dt", &w->dt) || get_doubles(params, "neg_a", w->neg_a, 5) ||
        get_doubles(params, "term_w", w->term_w, 15) || get_double(params, "w_task", &w->w_task) ||
        get_double(params, "fall_height", &w->fall_height) || get_double(params, "unstable_qvel", &w->unstable_qvel) ||
        get_double(params, "terminate", &terminate))
        return -1;
    w->terminate = terminate != 0.0;
    w->k_area = PyUnicode_InternFromString("area");
    w->k_progress = PyUnicode_InternFromString("progress");
    w->k_in_area = PyUnicode_InternFromString("in_area");
    w->k_terms = PyUnicode_InternFromString("reward_terms");
    w->k_events = PyUnicode_InternFromString("events");
    w->k_root = PyUnicode_InternFromString("task_root");
    w->k_hands = PyUnicode_InternFromString("task_hands");
    w->k_prec = PyUnicode_InternFromString("task_precision");
    w->k_done = PyUnicode_InternFromString("task_done");
    w->k_kind = PyUnicode_InternFromString("kind");
    w->v_fell = PyUnicode_InternFromString("fell");
    return PyErr_Occurred() ? -1 : 0;
}

/* ctrl(): ctrl[ctrl_adr] = mid + half * clip(action, -1, 1) for every worker. */
static PyObject *World_ctrl(World *w, PyObject *unused) {
    const double *a = D(w, B_ACTION), *mid = D(w, B_MID), *half = D(w, B_HALF);
    const long long *adr = L(w, B_CTRL_ADR);
    double *ctrl = D(w, B_CTRL);
    for (Py_ssize_t i = 0; i < w->n; i++)
        for (int j = 0; j < NJ; j++) {
            double x = a[NJ * i + j];
            x = x > -1.0 ? x : (x != x ? x : -1.0); /* np.maximum(x, -1): NaN stays NaN */
            x = x < 1.0 ? x : (x != x ? x : 1.0);
            ctrl[adr[NJ * i + j]] = mid[j] + half[j] * x;
        }
    Py_RETURN_NONE;
}

/* Both hands of worker i inside its assigned area (always false when unassigned: half extents < 0). */
static int hands_inside(World *w, Py_ssize_t i, double rel[3][3]) {
    const double *site = D(w, B_SITE), *ctr = D(w, B_W_CENTER) + 3 * i;
    const double *rot = D(w, B_W_ROT) + 9 * i, *half = D(w, B_W_HALF) + 3 * i;
    const long long *cols = L(w, B_TASK_SITES) + 3 * i;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++) rel[r][k] = site[3 * cols[r] + k] - ctr[k];
    int inside = 1;
    for (int h = 1; h < 3; h++)
        for (int k = 0; k < 3; k++) {
            double local = rel[h][0] * rot[k] + rel[h][1] * rot[3 + k] + rel[h][2] * rot[6 + k];
            inside &= fabs(local) <= half[k];
        }
    return inside;
}

/* Observation rows of all workers into `out` (N * OBS_DIM float32) given in_area. */
static void observe_all(World *w, double time, float *out) {
    State s = {D(w, B_XPOS), D(w, B_XMAT), D(w, B_QPOS), D(w, B_QVEL), D(w, B_SITE)};
    const long long *roots = L(w, B_ROOTS), *qpi = L(w, B_QPOS_IDX), *qvi = L(w, B_QVEL_IDX), *ee = L(w, B_EE);
    const long long *assigned = L(w, B_ASSIGNED);
    const unsigned char *has = U8(w, B_HAS_AREA), *in_area = U8(w, B_IN_AREA);
    const double *center = D(w, B_W_CENTER), *progress = D(w, B_PROGRESS);
    const double *assign_t = D(w, B_ASSIGN_T), *inv_phase = D(w, B_INV_PHASE);
    double row[OBS_DIM];
    for (Py_ssize_t i = 0; i < w->n; i++) {
        const double *target = has[i] ? center + 3 * i : s.xpos + 3 * roots[i];
        features_row(&s, roots[i], qpi + NQ * i, qvi + NV * i, ee + NEE * i, target, row);
        long long j = assigned[i] < 0 ? w->m : assigned[i];
        double phase = (time - assign_t[i]) * inv_phase[i];
        row[3] = progress[j];
        row[4] = in_area[i] ? 1.0 : 0.0;
        row[5] = phase > 1.5 ? 1.5 : phase; /* np.minimum(phase, 1.5) */
        store_row(row, out, 1, i);
    }
}

static int get_obs_out(World *w, PyObject *obj, Py_buffer *view) {
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0) return -1;
    if (view->itemsize != 4 || !view->format || view->format[strlen(view->format) - 1] != 'f' ||
        view->len != (Py_ssize_t)(w->n * OBS_DIM * 4)) {
        PyErr_SetString(PyExc_ValueError, "World: out must be a float32 (N, OBS_DIM) C-contiguous array");
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* observe(out, time): in_area (no progress) and observations of the current state. */
static PyObject *World_observe(World *w, PyObject *args) {
    PyObject *out_obj;
    double time;
    if (!PyArg_ParseTuple(args, "Od", &out_obj, &time)) return NULL;
    Py_buffer out;
    if (get_obs_out(w, out_obj, &out) < 0) return NULL;
    double rel[3][3];
    for (Py_ssize_t i = 0; i < w->n; i++) U8(w, B_IN_AREA)[i] = (unsigned char)hands_inside(w, i, rel);
    observe_all(w, time, out.buf);
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

static PyObject *make_info(World *w, Py_ssize_t i, const double t[4]) {
    long long a = L(w, B_ASSIGNED)[i];
    double prog = D(w, B_PROGRESS)[a < 0 ? w->m : a];
    PyObject *terms = PyDict_New(), *info = PyDict_New(), *v;
    if (!terms || !info) goto fail;
#define SET(d, k, expr) do { v = (expr); if (!v || PyDict_SetItem(d, k, v) < 0) { Py_XDECREF(v); goto fail; } Py_DECREF(v); } while (0)
    SET(terms, w->k_root, PyFloat_FromDouble(t[0]));
    SET(terms, w->k_hands, PyFloat_FromDouble(t[1]));
    SET(terms, w->k_prec, PyFloat_FromDouble(t[2]));
    SET(terms, w->k_done, PyFloat_FromDouble(t[3]));
    SET(info, w->k_area, PyLong_FromLongLong(a));
    SET(info, w->k_progress, PyFloat_FromDouble(prog));
    SET(info, w->k_in_area, PyBool_FromLong(U8(w, B_IN_AREA)[i]));
    if (PyDict_SetItem(info, w->k_terms, terms) < 0) goto fail;
    SET(info, w->k_events, PyList_New(0));
#undef SET
    Py_DECREF(terms);
    return info;
fail:
    Py_XDECREF(terms);
    Py_XDECREF(info);
    return NULL;
}

/* post(out, time, geom|None) -> (rewards: list[float], infos: list[dict], finished: list[int], slow: bool)
 *
 * After mj_step: hands-in-area, progress (areas reaching 1 are marked finished and listed), reward
 * terms, base fall flags into fallen_now (root too low, unstable qvel), the contact fast check (slow
 * is True when some contact pair needs the Python slow path) and the observations into `out`. */
static PyObject *World_post(World *w, PyObject *args) {
    PyObject *out_obj, *geom_obj;
    double time;
    if (!PyArg_ParseTuple(args, "OdO", &out_obj, &time, &geom_obj)) return NULL;
    Py_buffer out, geom;
    if (get_obs_out(w, out_obj, &out) < 0) return NULL;
    const Py_ssize_t n = w->n;
    const long long *assigned = L(w, B_ASSIGNED);
    const unsigned char *has = U8(w, B_HAS_AREA);
    unsigned char *in_area = U8(w, B_IN_AREA), *finished = U8(w, B_FINISHED);
    double *progress = D(w, B_PROGRESS), *open = D(w, B_OPEN), *done = D(w, B_DONE);
    const double *work_s = D(w, B_WORK_S);
    PyObject *fin_list = PyList_New(0), *rewards = NULL, *infos = NULL, *result = NULL;
    if (!fin_list) goto release_out;
    double rel[16][3][3], terms[16][4];
    double (*relp)[3][3] = n <= 16 ? rel : PyMem_Malloc(sizeof(double[3][3]) * n);
    double (*tp)[4] = n <= 16 ? terms : PyMem_Malloc(sizeof(double[4]) * n);
    if (!relp || !tp) { PyErr_NoMemory(); goto cleanup; }
    int any_assigned = 0;
    for (Py_ssize_t i = 0; i < n; i++) any_assigned |= has[i];
    if (!any_assigned) { /* nothing to work on: no task terms, nobody in an area */
        for (Py_ssize_t i = 0; i < n; i++) {
            in_area[i] = 0;
            tp[i][0] = tp[i][1] = tp[i][2] = tp[i][3] = 0.0;
        }
    } else {
        for (Py_ssize_t i = 0; i < n; i++) in_area[i] = (unsigned char)hands_inside(w, i, relp[i]);
        int masks_dirty = 0;
        for (Py_ssize_t i = 0; i < n; i++) { /* workers in order, each advancing its area */
            if (!in_area[i]) continue;
            long long j = assigned[i];
            double p = progress[j] + w->dt / work_s[j];
            progress[j] = p < 1.0 ? p : 1.0; /* min(1.0, p) */
            if (progress[j] >= 1.0 && !finished[j]) {
                finished[j] = 1;
                masks_dirty = 1;
                PyObject *jj = PyLong_FromLongLong(j);
                if (!jj || PyList_Append(fin_list, jj) < 0) { Py_XDECREF(jj); goto cleanup; }
                Py_DECREF(jj);
            }
        }
        if (masks_dirty)
            for (Py_ssize_t i = 0; i < n; i++) {
                int fin = finished[assigned[i] < 0 ? w->m : assigned[i]];
                open[i] = (has[i] && !fin) ? 1.0 : 0.0;
                done[i] = (has[i] && fin) ? w->w_task : 0.0;
            }
        for (Py_ssize_t i = 0; i < n; i++) {
            /* Kernels: root, hand_l, hand_r (Eq. 3-4), then hand_l, hand_r again with the precision exponent. */
            double kern[5];
            for (int r = 0; r < 5; r++) {
                const double *d = relp[i][r < 3 ? r : r - 2];
                kern[r] = exp((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * w->neg_a[r]);
            }
            for (int col = 0; col < 3; col++) {
                double acc = 0.0;
                for (int r = 0; r < 5; r++) acc += kern[r] * w->term_w[3 * r + col];
                tp[i][col] = acc * open[i];
            }
            tp[i][3] = done[i];
        }
    }
    /* Falls: root too low or numerically unstable (NaN counts); contacts checked below. */
    const double *xpos = D(w, B_XPOS), *qvel = D(w, B_QVEL);
    const long long *roots = L(w, B_ROOTS), *qvi = L(w, B_QVEL_IDX);
    unsigned char *fallen_now = U8(w, B_FALLEN_NOW);
    for (Py_ssize_t i = 0; i < n; i++) {
        int f = xpos[3 * roots[i] + 2] < w->fall_height;
        for (int k = 0; k < NV; k++) f |= !(fabs(qvel[qvi[NV * i + k]]) <= w->unstable_qvel);
        fallen_now[i] = (unsigned char)f;
    }
    int slow = 0;
    if (geom_obj != Py_None) {
        if (PyObject_GetBuffer(geom_obj, &geom, PyBUF_STRIDES | PyBUF_FORMAT) < 0) goto cleanup;
        const char *gf = geom.format ? geom.format : "B";
        if (*gf == '<' || *gf == '=' || *gf == '@') gf++;
        if (geom.ndim != 2 || geom.shape[1] != 2 || geom.itemsize != 4 || *gf != 'i') {
            PyErr_SetString(PyExc_ValueError, "World.post: geom must be the (ncon, 2) int32 contact geom view");
            PyBuffer_Release(&geom);
            goto cleanup;
        }
        /* Codes: floor 0, worker geom allowed on the ground 1, others 3: only (floor, allowed) sums to 1. */
        const long long *code = L(w, B_GEOM_CODE);
        long long sum = 0;
        int bad = 0;
        for (Py_ssize_t c = 0; c < geom.shape[0]; c++)
            for (int k = 0; k < 2; k++) {
                int g = *(const int *)((const char *)geom.buf + c * geom.strides[0] + k * geom.strides[1]);
                if (g < 0 || g >= w->ngeom) bad = 1; else sum += code[g];
            }
        slow = sum > geom.shape[0];
        PyBuffer_Release(&geom);
        if (bad) { PyErr_SetString(PyExc_IndexError, "World.post: contact geom id out of range"); goto cleanup; }
    }
    observe_all(w, time, out.buf);
    rewards = PyList_New(n);
    infos = PyList_New(n);
    if (!rewards || !infos) goto cleanup;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *r = PyFloat_FromDouble(tp[i][0] + tp[i][1] + tp[i][2] + tp[i][3]);
        PyObject *info = make_info(w, i, tp[i]);
        if (!r || !info) { Py_XDECREF(r); Py_XDECREF(info); goto cleanup; }
        PyList_SET_ITEM(rewards, i, r);
        PyList_SET_ITEM(infos, i, info);
    }
    result = Py_BuildValue("(OOOO)", rewards, infos, fin_list, slow ? Py_True : Py_False);
cleanup:
    if (relp && relp != rel) PyMem_Free(relp);
    if (tp && tp != terms) PyMem_Free(tp);
    Py_XDECREF(rewards);
    Py_XDECREF(infos);
    Py_XDECREF(fin_list);
release_out:
    PyBuffer_Release(&out);
    return result;
}

/* falls(infos) -> list[bool]: new falls of live workers get a {"kind": "fell"} event; fallen = fallen_now;
 * returns which workers terminate now (fallen and alive; all False without terminate_on_fall). */
static PyObject *World_falls(World *w, PyObject *infos) {
    if (!PyList_Check(infos) || PyList_GET_SIZE(infos) != w->n) {
        PyErr_SetString(PyExc_TypeError, "World.falls: infos must be the list returned by post");
        return NULL;
    }
    unsigned char *now = U8(w, B_FALLEN_NOW), *prev = U8(w, B_FALLEN);
    const unsigned char *alive = U8(w, B_ALIVE);
    PyObject *fell = PyList_New(w->n);
    if (!fell) return NULL;
    for (Py_ssize_t i = 0; i < w->n; i++) {
        if (now[i] && !prev[i] && alive[i]) {
            PyObject *events = PyDict_GetItem(PyList_GET_ITEM(infos, i), w->k_events);
            PyObject *ev = PyDict_New();
            if (!events || !ev || PyDict_SetItem(ev, w->k_kind, w->v_fell) < 0 || PyList_Append(events, ev) < 0) {
                Py_XDECREF(ev);
                Py_DECREF(fell);
                if (!PyErr_Occurred()) PyErr_SetString(PyExc_KeyError, "World.falls: info without events");
                return NULL;
            }
            Py_DECREF(ev);
        }
        prev[i] = now[i];
        PyObject *b = (w->terminate && now[i] && alive[i]) ? Py_True : Py_False;
        Py_INCREF(b);
        PyList_SET_ITEM(fell, i, b);
    }
    return fell;
}

static PyMethodDef World_methods[] = {
    {"ctrl", (PyCFunction)World_ctrl, METH_NOARGS, "ctrl[ctrl_adr] = mid + half * clip(action, -1, 1)."},
    {"post", (PyCFunction)World_post, METH_VARARGS, "post(out, time, geom|None) -> (rewards, infos, finished, slow)."},
    {"observe", (PyCFunction)World_observe, METH_VARARGS, "observe(out, time): in_area and observations, no stepping."},
    {"falls", (PyCFunction)World_falls, METH_O, "falls(infos) -> terminations of this step (list of bool)."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject WorldType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "workers._kernel.World",
    .tp_basicsize = sizeof(World),
    .tp_dealloc = (destructor)World_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Per-step kernel of one SiteWorld: World(arrays, params).",
    .tp_methods = World_methods,
    .tp_init = (initproc)World_init,
    .tp_new = PyType_GenericNew,
};

/* ---------------------------------------------------------------- skill env */

/* The per-step work of one workers.skill_env.SkillEnv (one worker, one work area) in one object, so a
 * training step is ctrl(action) -> mj_step -> post(geom, out): a few microseconds of GIL-held work around
 * mj_step, which releases the GIL, so that envs stepped on several threads overlap.
 * It follows SkillEnv's Python reference step (`SkillEnv.step_python`) operation by operation, in the
 * same order and with the same NaN rules (numpy's clip/minimum/maximum, Python's min/max, round half to
 * even), so both give the same bits; tests/test_skill_env.py holds them to it. */

enum {
    S_CTRL, S_CTRL_IDX, S_XPOS, S_XMAT, S_QPOS, S_QVEL, S_SITE, S_QPOS_IDX, S_QVEL_IDX, S_EE, S_HANDS,
    S_BAD_GROUND, S_SCALES, S_LO, S_HI, S_MID, S_HALF, S_STATE, NS
};
static const char *S_NAMES[NS] = {"ctrl", "ctrl_idx", "xpos", "xmat", "qpos", "qvel", "site_xpos", "qpos_idx",
                                  "qvel_idx", "ee_idx", "hand_sites", "bad_ground", "scales", "lo", "hi", "mid", "half",
                                  "state"};
static const char S_KINDS[NS] = {'d', 'q', 'd', 'd', 'd', 'd', 'd', 'q', 'q', 'q', 'q', '?', 'd', 'd', 'd', 'd', 'd', 'd'};
static const char S_WRITE[NS] = {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
/* state: t [s], progress [0-1], in_area {0,1}, fallen {0,1} */
enum { ST_T, ST_PROGRESS, ST_IN_AREA, ST_FALLEN, ST_LEN };
/* episode (set_episode): centre (3), cos yaw, sin yaw, half extents (3), work_s, episode end, duration */
enum { E_CX, E_CY, E_CZ, E_COS, E_SIN, E_HX, E_HY, E_HZ, E_WORK_S, E_END, E_DURATION, E_LEN };

typedef struct {
    PyObject_HEAD
    Py_buffer b[NS];
    int nheld;
    Py_buffer ref; /* the episode's reference qpos (T, NQ) */
    int has_ref;
    Py_ssize_t ref_rows, ngeom;
    long long root, floor;
    int absolute;
    double dt, ref_dt, w_task, w_root, w_hands, w_precision, a_root, a_hand, a_precision, fall_height, upright,
        unstable_qvel;
    double ep[E_LEN];
    PyObject *k_terms, *k_root, *k_hands, *k_prec, *k_done, *k_progress, *k_in_area, *k_fallen, *k_t, *k_hand_dist,
        *k_success;
} SkillStep;

#define SD(w, k) ((double *)(w)->b[k].buf)
#define SL(w, k) ((const long long *)(w)->b[k].buf)

static void SkillStep_dealloc(SkillStep *w) {
    for (int k = 0; k < w->nheld; k++) PyBuffer_Release(&w->b[k]);
    if (w->has_ref) PyBuffer_Release(&w->ref);
    PyObject **keys[] = {&w->k_terms, &w->k_root, &w->k_hands, &w->k_prec, &w->k_done, &w->k_progress,
                         &w->k_in_area, &w->k_fallen, &w->k_t, &w->k_hand_dist, &w->k_success};
    for (size_t k = 0; k < sizeof(keys) / sizeof(keys[0]); k++) Py_CLEAR(*keys[k]);
    Py_TYPE(w)->tp_free((PyObject *)w);
}

/* SkillStep(arrays: dict[str, ndarray], params: dict[str, float]) */
static int SkillStep_init(SkillStep *w, PyObject *args, PyObject *kw) {
    PyObject *arrays, *params;
    if (!PyArg_ParseTuple(args, "O!O!", &PyDict_Type, &arrays, &PyDict_Type, &params)) return -1;
    if (w->nheld) { PyErr_SetString(PyExc_RuntimeError, "SkillStep: already initialised"); return -1; }
    for (int k = 0; k < NS; k++) {
        PyObject *a = PyDict_GetItemString(arrays, S_NAMES[k]);
        if (!a) { PyErr_Format(PyExc_KeyError, "SkillStep: missing array %s", S_NAMES[k]); return -1; }
        if (get_buf(a, &w->b[k], S_KINDS[k], 0, S_WRITE[k], S_NAMES[k]) < 0) return -1;
        w->nheld = k + 1;
    }
    Py_ssize_t nbody = buf_len(&w->b[S_XPOS]) / 3, nsite = buf_len(&w->b[S_SITE]) / 3;
    w->ngeom = buf_len(&w->b[S_BAD_GROUND]);
    struct { int k; Py_ssize_t len; } shapes[] = {
        {S_CTRL_IDX, NJ}, {S_XMAT, nbody * 9}, {S_QPOS_IDX, NQ}, {S_QVEL_IDX, NV}, {S_EE, NEE}, {S_HANDS, 2},
        {S_SCALES, NJ}, {S_LO, NJ}, {S_HI, NJ}, {S_MID, NJ}, {S_HALF, NJ}, {S_STATE, ST_LEN}};
    for (size_t s = 0; s < sizeof(shapes) / sizeof(shapes[0]); s++) {
        if (buf_len(&w->b[shapes[s].k]) != shapes[s].len) {
            PyErr_Format(PyExc_ValueError, "SkillStep: %s has %zd items, expected %zd", S_NAMES[shapes[s].k],
                         buf_len(&w->b[shapes[s].k]), shapes[s].len);
            return -1;
        }
    }
    double root, floor, absolute;
    if (get_double(params, "root_body", &root) || get_double(params, "floor_geom", &floor) ||
        get_double(params, "absolute", &absolute) || get_double(params, "dt", &w->dt) ||
        get_double(params, "ref_dt", &w->ref_dt) || get_double(params, "w_task", &w->w_task) ||
        get_double(params, "w_root", &w->w_root) || get_double(params, "w_hands", &w->w_hands) ||
        get_double(params, "w_precision", &w->w_precision) || get_double(params, "a_root", &w->a_root) ||
        get_double(params, "a_hand", &w->a_hand) || get_double(params, "a_precision", &w->a_precision) ||
        get_double(params, "fall_height", &w->fall_height) || get_double(params, "upright_height", &w->upright) ||
        get_double(params, "unstable_qvel", &w->unstable_qvel))
        return -1;
    w->root = (long long)root, w->floor = (long long)floor, w->absolute = absolute != 0.0;
    if (check_index(&w->root, 1, nbody, "root_body") || check_index(&w->floor, 1, w->ngeom, "floor_geom") ||
        check_index(SL(w, S_CTRL_IDX), NJ, buf_len(&w->b[S_CTRL]), "ctrl_idx") ||
        check_index(SL(w, S_QPOS_IDX), NQ, buf_len(&w->b[S_QPOS]), "qpos_idx") ||
        check_index(SL(w, S_QVEL_IDX), NV, buf_len(&w->b[S_QVEL]), "qvel_idx") ||
        check_index(SL(w, S_EE), NEE, nsite, "ee_idx") || check_index(SL(w, S_HANDS), 2, nsite, "hand_sites"))
        return -1;
    PyObject **keys[] = {&w->k_terms, &w->k_root, &w->k_hands, &w->k_prec, &w->k_done, &w->k_progress,
                         &w->k_in_area, &w->k_fallen, &w->k_t, &w->k_hand_dist, &w->k_success};
    const char *names[] = {"reward_terms", "task_root", "task_hands", "task_precision", "task_done", "progress",
                           "in_area", "fallen", "t", "hand_dist", "is_success"};
    for (size_t k = 0; k < sizeof(keys) / sizeof(keys[0]); k++)
        if (!(*keys[k] = PyUnicode_InternFromString(names[k]))) return -1;
    return 0;
}

/* set_episode(ref_qpos (T, NQ) float64, episode (E_LEN,) float64): the reference and work area of an episode. */
static PyObject *SkillStep_set_episode(SkillStep *w, PyObject *args) {
    PyObject *ref_obj, *ep_obj;
    if (!PyArg_ParseTuple(args, "OO", &ref_obj, &ep_obj)) return NULL;
    Py_buffer ref;
    if (get_buf(ref_obj, &ref, 'd', NQ, 0, "ref_qpos") < 0) return NULL;
    if (buf_len(&ref) % NQ) {
        PyErr_Format(PyExc_ValueError, "SkillStep.set_episode: ref_qpos has %zd items, not rows of %d", buf_len(&ref), NQ);
        PyBuffer_Release(&ref);
        return NULL;
    }
    Py_buffer ep;
    if (get_buf(ep_obj, &ep, 'd', E_LEN, 0, "episode") < 0) { PyBuffer_Release(&ref); return NULL; }
    memcpy(w->ep, ep.buf, sizeof(double) * E_LEN);
    PyBuffer_Release(&ep);
    if (w->has_ref) PyBuffer_Release(&w->ref);
    w->ref = ref, w->has_ref = 1, w->ref_rows = buf_len(&ref) / NQ;
    Py_RETURN_NONE;
}

static double np_clip(double x, double lo, double hi) { /* numpy's clip: max then min, NaN stays NaN */
    x = x != x ? x : (x > lo ? x : lo);
    return x != x ? x : (x < hi ? x : hi);
}

/* ctrl[ctrl_idx] = SkillEnv.targets(act) at the current time (no Python objects). */
static void skill_ctrl(SkillStep *w, const double act[NJ]) {
    double *ctrl = SD(w, S_CTRL);
    const long long *adr = SL(w, S_CTRL_IDX);
    const double *lo = SD(w, S_LO), *hi = SD(w, S_HI), *scale = SD(w, S_SCALES);
    if (w->absolute) { /* workers.body.action_to_target: mid + half * minimum(maximum(a, -1), 1) */
        const double *mid = SD(w, S_MID), *half = SD(w, S_HALF);
        for (int j = 0; j < NJ; j++) {
            double x = act[j];
            x = x > -1.0 ? x : (x != x ? x : -1.0);
            x = x < 1.0 ? x : (x != x ? x : 1.0);
            ctrl[adr[j]] = mid[j] + half[j] * x;
        }
        return;
    }
    /* Reference.index: int(min(max(round(t / dt), 0), T - 1)), round half to even */
    double r = nearbyint(SD(w, S_STATE)[ST_T] / w->ref_dt);
    Py_ssize_t i = r > 0.0 ? (r < (double)(w->ref_rows - 1) ? (Py_ssize_t)r : w->ref_rows - 1) : 0;
    const double *ref = (const double *)w->ref.buf + NQ * i + 7;
    for (int j = 0; j < NJ; j++) /* residual_to_target: clip(ref + scale * clip(a, -1, 1), lo, hi) */
        ctrl[adr[j]] = np_clip(ref[j] + scale[j] * np_clip(act[j], -1.0, 1.0), lo[j], hi[j]);
}

/* ctrl(action (NJ,) float32|float64): ctrl[ctrl_idx] = SkillEnv.targets(action) at the current time. */
static PyObject *SkillStep_ctrl(SkillStep *w, PyObject *action_obj) {
    if (!w->has_ref) { PyErr_SetString(PyExc_RuntimeError, "SkillStep.ctrl before set_episode"); return NULL; }
    Py_buffer a;
    if (get_buf(action_obj, &a, 'F', NJ, 0, "action") < 0) return NULL;
    if (buf_len(&a) != NJ) {
        PyErr_Format(PyExc_ValueError, "SkillStep.ctrl: action has %zd items, expected %d", buf_len(&a), NJ);
        PyBuffer_Release(&a);
        return NULL;
    }
    double act[NJ];
    for (int j = 0; j < NJ; j++) act[j] = a.itemsize == 4 ? (double)((const float *)a.buf)[j] : ((const double *)a.buf)[j];
    PyBuffer_Release(&a);
    skill_ctrl(w, act);
    Py_RETURN_NONE;
}

/* Python's x ** 2 is libm's pow(x, 2.0), which is not always x * x to the last bit: call pow itself (a
 * volatile exponent keeps the compiler from turning it into x * x). */
static double sq(double x) {
    volatile double two = 2.0;
    return pow(x, two);
}
static double py_max(double a, double b) { return b > a ? b : a; } /* builtin max(a, b) */

typedef struct {
    int in_area, finished, unstable, fallen, truncated, success_known, success;
    double terms[4], reward, hand_dist, t, progress;
} SkillOut;

/* The arithmetic of one step after mj_step (no Python objects). */
static void skill_post(SkillStep *w, const int *geom, Py_ssize_t ncon, float *out, SkillOut *o) {
    double *st = SD(w, S_STATE);
    const double *ep = w->ep, *site = SD(w, S_SITE), *xpos = SD(w, S_XPOS);
    const double *qpos = SD(w, S_QPOS), *qvel = SD(w, S_QVEL);
    const long long *hs = SL(w, S_HANDS);
    st[ST_T] += w->dt;
    const double *h[2] = {site + 3 * hs[0], site + 3 * hs[1]};
    double cx = ep[E_CX], cy = ep[E_CY], cz = ep[E_CZ], c = ep[E_COS], s = ep[E_SIN];
    int inside = 1; /* workers.tasks.hands_in_area */
    for (int k = 0; k < 2 && inside; k++) {
        double dx = h[k][0] - cx, dy = h[k][1] - cy;
        if (fabs(c * dx + s * dy) > ep[E_HX] || fabs(-s * dx + c * dy) > ep[E_HY] || fabs(h[k][2] - cz) > ep[E_HZ])
            inside = 0;
    }
    o->in_area = inside;
    if (inside) { /* advance_progress: min(1.0, p + dt / work_s) */
        double p = st[ST_PROGRESS] + w->dt / ep[E_WORK_S];
        st[ST_PROGRESS] = p < 1.0 ? p : 1.0;
    }
    o->finished = st[ST_PROGRESS] >= 1.0;
    const double *root = xpos + 3 * w->root;
    if (o->finished) { /* task_reward_terms */
        o->terms[0] = o->terms[1] = o->terms[2] = 0.0;
        o->terms[3] = w->w_task;
    } else {
        double r_root = exp(-w->a_root * (sq(cx - root[0]) + sq(cy - root[1]) + sq(cz - root[2]))) / 2.0;
        double d2[2], r_hands = 0.0, r_prec = 0.0;
        for (int k = 0; k < 2; k++) d2[k] = sq(cx - h[k][0]) + sq(cy - h[k][1]) + sq(cz - h[k][2]);
        for (int k = 0; k < 2; k++) r_hands += exp(-w->a_hand * d2[k]);
        r_hands /= 2.0;
        if (w->w_precision != 0.0) {
            for (int k = 0; k < 2; k++) r_prec += exp(-w->a_precision * d2[k]);
            r_prec /= 2.0;
        }
        o->terms[0] = w->w_task * w->w_root * r_root;
        o->terms[1] = w->w_task * w->w_hands * r_hands;
        o->terms[2] = w->w_task * w->w_precision * r_prec;
        o->terms[3] = 0.0;
    }
    o->reward = o->terms[0] + o->terms[1] + o->terms[2] + o->terms[3];
    /* unstable: qpos @ qpos not finite, or max(qvel.max(), -qvel.min()) > limit (NaN compares False) */
    const long long *qpi = SL(w, S_QPOS_IDX), *qvi = SL(w, S_QVEL_IDX);
    Py_ssize_t nq = buf_len(&w->b[S_QPOS]), nv = buf_len(&w->b[S_QVEL]);
    double qq = 0.0, vmax = qvel[0], vmin = qvel[0];
    for (Py_ssize_t k = 0; k < nq; k++) qq += qpos[k] * qpos[k];
    for (Py_ssize_t k = 1; k < nv; k++) { /* numpy max/min propagate NaN */
        double v = qvel[k];
        vmax = (vmax != vmax || v != v) ? NAN : (v > vmax ? v : vmax);
        vmin = (vmin != vmin || v != v) ? NAN : (v < vmin ? v : vmin);
    }
    o->unstable = !isfinite(qq) || py_max(vmax, -vmin) > w->unstable_qvel;
    int fallen = o->unstable || root[2] < w->fall_height;
    const unsigned char *bad = (const unsigned char *)w->b[S_BAD_GROUND].buf;
    for (Py_ssize_t k = 0; k < ncon && !fallen; k++) {
        int g0 = geom[2 * k], g1 = geom[2 * k + 1];
        fallen = (g0 == w->floor && bad[g1]) || (g1 == w->floor && bad[g0]);
    }
    o->fallen = fallen;
    st[ST_IN_AREA] = inside, st[ST_FALLEN] = fallen;
    o->t = st[ST_T], o->progress = st[ST_PROGRESS];
    o->truncated = !fallen && o->t >= ep[E_END] - 1e-9;
    int upright = root[2] > w->upright;
    double hd[2];
    for (int k = 0; k < 2; k++) hd[k] = sqrt(sq(h[k][0] - cx) + sq(h[k][1] - cy) + sq(h[k][2] - cz));
    o->hand_dist = py_max(hd[0], hd[1]);
    o->success_known = fallen || o->truncated;
    o->success = o->finished && upright && !fallen;
    if (o->unstable) {
        memset(out, 0, sizeof(float) * OBS_DIM);
        return;
    }
    State sv = {xpos, SD(w, S_XMAT), qpos, qvel, site};
    double row[OBS_DIM], target[3] = {cx, cy, cz}, phase = o->t / ep[E_DURATION];
    features_row(&sv, w->root, qpi, qvi, SL(w, S_EE), target, row);
    row[3] = o->progress;
    row[4] = inside ? 1.0 : 0.0;
    row[5] = (phase < 1.5 || phase != phase) ? phase : 1.5; /* np.minimum(phase, 1.5) */
    store_row(row, out, 1, 0);
}

/* The info dict of one step: reward terms, progress, in_area, fallen, t, hand_dist (+ is_success). */
static PyObject *skill_info(SkillStep *w, const SkillOut *o) {
    PyObject *terms = PyDict_New(), *info = PyDict_New(), *v;
    if (!terms || !info) goto fail;
#define SETK(d, k, expr) do { v = (expr); if (!v || PyDict_SetItem(d, k, v) < 0) { Py_XDECREF(v); goto fail; } Py_DECREF(v); } while (0)
    SETK(terms, w->k_root, PyFloat_FromDouble(o->terms[0]));
    SETK(terms, w->k_hands, PyFloat_FromDouble(o->terms[1]));
    SETK(terms, w->k_prec, PyFloat_FromDouble(o->terms[2]));
    SETK(terms, w->k_done, PyFloat_FromDouble(o->terms[3]));
    if (PyDict_SetItem(info, w->k_terms, terms) < 0) goto fail;
    Py_CLEAR(terms);
    SETK(info, w->k_progress, PyFloat_FromDouble(o->progress));
    SETK(info, w->k_in_area, PyBool_FromLong(o->in_area));
    SETK(info, w->k_fallen, PyBool_FromLong(o->fallen));
    SETK(info, w->k_t, PyFloat_FromDouble(o->t));
    SETK(info, w->k_hand_dist, PyFloat_FromDouble(o->hand_dist));
    if (o->success_known) SETK(info, w->k_success, PyBool_FromLong(o->success));
#undef SETK
    return info;
fail:
    Py_XDECREF(terms);
    Py_XDECREF(info);
    return NULL;
}

/* (reward, terminated, truncated, info) of one step. */
static PyObject *skill_result(SkillStep *w, const SkillOut *o) {
    PyObject *info = skill_info(w, o);
    if (!info) return NULL;
    return Py_BuildValue("(dNNN)", o->reward, PyBool_FromLong(o->fallen), PyBool_FromLong(o->truncated), info);
}

/* post(geom (ncon, 2) int32, out (OBS_DIM,) float32) -> (reward, terminated, truncated, info) */
static PyObject *SkillStep_post(SkillStep *w, PyObject *args) {
    PyObject *geom_obj, *out_obj;
    if (!PyArg_ParseTuple(args, "OO", &geom_obj, &out_obj)) return NULL;
    if (!w->has_ref) { PyErr_SetString(PyExc_RuntimeError, "SkillStep.post before set_episode"); return NULL; }
    Py_buffer geom, out;
    if (PyObject_GetBuffer(geom_obj, &geom, PyBUF_STRIDES | PyBUF_FORMAT) < 0) return NULL;
    const char *gf = geom.format ? geom.format : "B";
    if (*gf == '<' || *gf == '=' || *gf == '@') gf++;
    if (geom.ndim != 2 || geom.shape[1] != 2 || geom.itemsize != 4 || *gf != 'i') {
        PyErr_SetString(PyExc_ValueError, "SkillStep.post: geom must be the (ncon, 2) int32 contact geom view");
        PyBuffer_Release(&geom);
        return NULL;
    }
    Py_ssize_t ncon = geom.shape[0];
    int small[2 * 64], *g = ncon <= 64 ? small : PyMem_Malloc(sizeof(int) * 2 * ncon);
    if (!g) { PyBuffer_Release(&geom); return PyErr_NoMemory(); }
    int ok = 1;
    for (Py_ssize_t c = 0; c < ncon; c++)
        for (int k = 0; k < 2; k++) {
            int id = *(const int *)((const char *)geom.buf + c * geom.strides[0] + k * geom.strides[1]);
            ok &= id >= 0 && id < w->ngeom;
            g[2 * c + k] = id;
        }
    PyBuffer_Release(&geom);
    if (!ok) {
        PyErr_SetString(PyExc_IndexError, "SkillStep.post: contact geom id out of range");
    } else if (get_buf(out_obj, &out, 'F', OBS_DIM, 1, "out") < 0) {
        ok = 0;
    } else if (out.itemsize != 4 || buf_len(&out) != OBS_DIM) {
        PyErr_SetString(PyExc_ValueError, "SkillStep.post: out must be a float32 (OBS_DIM,) array");
        PyBuffer_Release(&out);
        ok = 0;
    }
    if (!ok) {
        if (g != small) PyMem_Free(g);
        return NULL;
    }
    SkillOut o; /* a few microseconds: released, the GIL would only invite a switch to another thread */
    skill_post(w, g, ncon, out.buf, &o);
    if (g != small) PyMem_Free(g);
    PyBuffer_Release(&out);
    return skill_result(w, &o);
}

static PyMethodDef SkillStep_methods[] = {
    {"set_episode", (PyCFunction)SkillStep_set_episode, METH_VARARGS, "set_episode(ref_qpos, episode)."},
    {"ctrl", (PyCFunction)SkillStep_ctrl, METH_O, "ctrl(action): ctrl[ctrl_idx] = the env's PD targets."},
    {"post", (PyCFunction)SkillStep_post, METH_VARARGS, "post(geom, out) -> (reward, terminated, truncated, info)."},
    {NULL, NULL, 0, NULL}};

static PyTypeObject SkillStepType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "workers._kernel.SkillStep",
    .tp_basicsize = sizeof(SkillStep),
    .tp_dealloc = (destructor)SkillStep_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Per-step kernel of one SkillEnv: SkillStep(arrays, params).",
    .tp_methods = SkillStep_methods,
    .tp_init = (initproc)SkillStep_init,
    .tp_new = PyType_GenericNew,
};

/* ------------------------------------------------------------- batched skill-env stepping
 *
 * step_batch steps N SkillSteps, each with its own mjModel/mjData, on n_threads threads with the GIL
 * released: per env the PD targets (skill_ctrl), `substeps` calls of mj_step and the arithmetic after
 * it (skill_post), exactly what SkillEnv.step does one env at a time, so the numbers are the same bits.
 * Only the info dicts are built afterwards, with the GIL. mj_step is called through the address of the
 * function in the libmujoco that the `mujoco` package loaded (workers/training/batched_vec.py), so this
 * module needs MuJoCo's headers to build but links against nothing. */

typedef void (*mj_step_fn)(const mjModel *, mjData *);

typedef struct {
    SkillStep *w;
    const mjModel *m;
    mjData *d;
    const void *act; /* NJ float32 or float64 */
    float *obs;      /* OBS_DIM */
    SkillOut o;
    int bad_geom;    /* a contact geom id outside [0, ngeom) */
} BatchItem;

typedef struct {
    BatchItem *items;
    Py_ssize_t lo, hi;
    int substeps, act_f32;
    mj_step_fn step;
} BatchJob;

static void *batch_run(void *arg) {
    BatchJob *job = (BatchJob *)arg;
    for (Py_ssize_t i = job->lo; i < job->hi; i++) {
        BatchItem *it = &job->items[i];
        double act[NJ];
        for (int j = 0; j < NJ; j++)
            act[j] = job->act_f32 ? (double)((const float *)it->act)[j] : ((const double *)it->act)[j];
        skill_ctrl(it->w, act);
        for (int k = 0; k < job->substeps; k++) job->step(it->m, it->d);
        int ncon = it->d->ncon, small[2 * 64];
        int *g = ncon <= 64 ? small : malloc(sizeof(int) * 2 * (size_t)ncon);
        if (!g) { it->bad_geom = 2; continue; }
        for (int c = 0; c < ncon; c++)
            for (int k = 0; k < 2; k++) {
                int id = it->d->contact[c].geom[k];
                if (id < 0 || id >= it->w->ngeom) it->bad_geom = 1;
                g[2 * c + k] = id;
            }
        if (!it->bad_geom) skill_post(it->w, g, ncon, it->obs, &it->o);
        if (g != small) free(g);
    }
    return NULL;
}

#define MAX_BATCH_THREADS 64

/* step_batch(steps, sims, mj_step, substeps, actions, obs, rewards, terminated, truncated, n_threads)
 *   -> list of info dicts.  sims: (N, 2) int64 (mjModel*, mjData*) addresses; actions (N, NJ) float32 or
 *   float64; obs (N, OBS_DIM) float32, rewards (N,) float64, terminated/truncated (N,) bool, written. */
static PyObject *py_step_batch(PyObject *self, PyObject *args) {
    PyObject *steps_obj, *sims_obj, *act_obj, *obs_obj, *rew_obj, *term_obj, *trunc_obj;
    unsigned long long step_addr;
    int substeps, n_threads;
    if (!PyArg_ParseTuple(args, "OOKiOOOOOi", &steps_obj, &sims_obj, &step_addr, &substeps, &act_obj, &obs_obj,
                          &rew_obj, &term_obj, &trunc_obj, &n_threads))
        return NULL;
    if (substeps < 1 || n_threads < 1 || !step_addr) {
        PyErr_SetString(PyExc_ValueError, "step_batch: substeps and n_threads must be >= 1, mj_step non-null");
        return NULL;
    }
    PyObject *seq = PySequence_Fast(steps_obj, "step_batch: steps must be a sequence of SkillStep");
    if (!seq) return NULL;
    Py_ssize_t n = PySequence_Fast_GET_SIZE(seq);
    Py_buffer b[6];
    int held = 0;
    PyObject *result = NULL;
    BatchItem *items = NULL;
    const char kinds[6] = {'q', 'F', 'F', 'd', '?', '?'};
    PyObject *objs[6] = {sims_obj, act_obj, obs_obj, rew_obj, term_obj, trunc_obj};
    const char *names[6] = {"sims", "actions", "obs", "rewards", "terminated", "truncated"};
    const Py_ssize_t lens[6] = {2 * n, NJ * n, OBS_DIM * n, n, n, n};
    const int writable[6] = {0, 0, 1, 1, 1, 1};
    for (; held < 6; held++)
        if (get_buf(objs[held], &b[held], kinds[held], lens[held], writable[held], names[held]) < 0) goto done;
    for (int k = 0; k < 6; k++)
        if (buf_len(&b[k]) != lens[k]) {
            PyErr_Format(PyExc_ValueError, "step_batch: %s has %zd items, expected %zd", names[k], buf_len(&b[k]), lens[k]);
            goto done;
        }
    if (b[2].itemsize != 4) { PyErr_SetString(PyExc_TypeError, "step_batch: obs must be float32"); goto done; }
    if (!(items = PyMem_Calloc(n ? n : 1, sizeof(BatchItem)))) { PyErr_NoMemory(); goto done; }
    const long long *sims = (const long long *)b[0].buf;
    int act_f32 = b[1].itemsize == 4;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *o = PySequence_Fast_GET_ITEM(seq, i);
        if (!PyObject_TypeCheck(o, &SkillStepType)) {
            PyErr_Format(PyExc_TypeError, "step_batch: steps[%zd] is not a SkillStep", i);
            goto done;
        }
        SkillStep *w = (SkillStep *)o;
        const mjModel *m = (const mjModel *)(uintptr_t)sims[2 * i];
        mjData *d = (mjData *)(uintptr_t)sims[2 * i + 1];
        if (!w->has_ref) { PyErr_Format(PyExc_RuntimeError, "step_batch: steps[%zd] before set_episode", i); goto done; }
        /* The SkillStep's arrays are views of this MjData, and the model's sizes match them. */
        if (!m || !d || (double *)w->b[S_QPOS].buf != d->qpos || (double *)w->b[S_CTRL].buf != d->ctrl ||
            buf_len(&w->b[S_QPOS]) != m->nq || buf_len(&w->b[S_QVEL]) != m->nv || w->ngeom != m->ngeom) {
            PyErr_Format(PyExc_ValueError, "step_batch: sims[%zd] is not the (model, data) of steps[%zd]", i, i);
            goto done;
        }
        items[i].w = w, items[i].m = m, items[i].d = d;
        items[i].act = (const char *)b[1].buf + (size_t)i * NJ * b[1].itemsize;
        items[i].obs = (float *)b[2].buf + (size_t)i * OBS_DIM;
    }
    int nt = n_threads < n ? n_threads : (int)n;
    if (nt > MAX_BATCH_THREADS) nt = MAX_BATCH_THREADS;
    if (nt < 1) nt = 1;
    BatchJob jobs[MAX_BATCH_THREADS];
    pthread_t tids[MAX_BATCH_THREADS];
    int started[MAX_BATCH_THREADS] = {0};
    for (int t = 0; t < nt; t++) { /* contiguous, near-equal shares, as workers.training.split_envs */
        jobs[t].items = items, jobs[t].substeps = substeps, jobs[t].act_f32 = act_f32;
        jobs[t].step = (mj_step_fn)(uintptr_t)step_addr;
        jobs[t].lo = (Py_ssize_t)llround((double)t * (double)n / nt);
        jobs[t].hi = (Py_ssize_t)llround((double)(t + 1) * (double)n / nt);
    }
    Py_BEGIN_ALLOW_THREADS
    for (int t = 1; t < nt; t++) started[t] = pthread_create(&tids[t], NULL, batch_run, &jobs[t]) == 0;
    for (int t = 1; t < nt; t++) if (!started[t]) batch_run(&jobs[t]); /* no thread: run it here */
    batch_run(&jobs[0]);
    for (int t = 1; t < nt; t++) if (started[t]) pthread_join(tids[t], NULL);
    Py_END_ALLOW_THREADS
    double *rew = (double *)b[3].buf;
    unsigned char *term = (unsigned char *)b[4].buf, *trunc = (unsigned char *)b[5].buf;
    for (Py_ssize_t i = 0; i < n; i++) {
        if (items[i].bad_geom) {
            if (items[i].bad_geom == 2) PyErr_NoMemory();
            else PyErr_Format(PyExc_IndexError, "step_batch: env %zd has a contact geom id out of range", i);
            goto done;
        }
        rew[i] = items[i].o.reward, term[i] = (unsigned char)items[i].o.fallen, trunc[i] = (unsigned char)items[i].o.truncated;
    }
    if (!(result = PyList_New(n))) goto done;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *info = skill_info(items[i].w, &items[i].o);
        if (!info) { Py_CLEAR(result); goto done; }
        PyList_SET_ITEM(result, i, info);
    }
done:
    for (int k = 0; k < held; k++) PyBuffer_Release(&b[k]);
    PyMem_Free(items);
    Py_DECREF(seq);
    return result;
}

/* ---------------------------------------------------------------- closed-loop reach (tie by tie) */

/* workers/tie_points.py ReachFeedback.apply, the same algorithm in float64: per arm a damped least-squares
 * step from the measured hand to its target through the site Jacobian, clamped joints dropped and the step
 * re-solved (the tool arm with its trunk joints; with `stall` > 0 also when the arm's own step leaves more than
 * half the error while the hand is within `stall` metres of its target), accumulated into `offset` and kept inside the joint ranges. mj_jacSite is called through
 * its address in the loaded libmujoco (as mj_step in step_batch). The 3x3 systems are solved by Gaussian
 * elimination with partial pivoting (numpy's LAPACK gesv does the same; the results agree to rounding). */

typedef void (*mj_jac_site_fn)(const mjModel *, const mjData *, mjtNum *, mjtNum *, int);

#define RF_MAXC 8 /* columns of one solve: 5 arm joints + up to 3 trunk joints */

/* x = (S S^T + lam2 I)^-1 err, S (3, n) row-major with row stride RF_MAXC; returns 0 if singular. */
static int rf_solve3(const double *S, int n, double lam2, const double err[3], double x[3]) {
    double a[3][4];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            double acc = 0.0;
            for (int k = 0; k < n; k++) acc += S[r * RF_MAXC + k] * S[c * RF_MAXC + k];
            a[r][c] = acc + (r == c ? lam2 : 0.0);
        }
        a[r][3] = err[r];
    }
    for (int col = 0; col < 3; col++) {
        int piv = col;
        for (int r = col + 1; r < 3; r++)
            if (fabs(a[r][col]) > fabs(a[piv][col])) piv = r;
        if (a[piv][col] == 0.0) return 0;
        if (piv != col)
            for (int c = 0; c < 4; c++) { double t = a[col][c]; a[col][c] = a[piv][c]; a[piv][c] = t; }
        for (int r = col + 1; r < 3; r++) {
            double f = a[r][col] / a[col][col];
            for (int c = col; c < 4; c++) a[r][c] -= f * a[col][c];
        }
    }
    for (int r = 2; r >= 0; r--) {
        double acc = a[r][3];
        for (int c = r + 1; c < 3; c++) acc -= a[r][c] * x[c];
        x[r] = acc / a[r][r];
    }
    return 1;
}

/* out (n,) = S^T x */
static void rf_back(const double *S, int n, const double x[3], double *out) {
    for (int k = 0; k < n; k++) out[k] = S[k] * x[0] + S[RF_MAXC + k] * x[1] + S[2 * RF_MAXC + k] * x[2];
}

static PyObject *py_reach_feedback(PyObject *self, PyObject *args) {
    unsigned long long maddr, daddr, jaddr;
    PyObject *o_sites, *o_qvel, *o_arms, *o_trunk, *o_targets, *o_joints, *o_ranges, *o_off, *o_jac;
    double gain, damping, dt, tau_s, stall;
    int tool;
    if (!PyArg_ParseTuple(args, "KKKOOOOOOOOOddddid", &maddr, &daddr, &jaddr, &o_sites, &o_qvel, &o_arms, &o_trunk,
                          &o_targets, &o_joints, &o_ranges, &o_off, &o_jac, &gain, &damping, &dt, &tau_s, &tool,
                          &stall))
        return NULL;
    const mjModel *m = (const mjModel *)(uintptr_t)maddr;
    const mjData *d = (const mjData *)(uintptr_t)daddr;
    mj_jac_site_fn jac_site = (mj_jac_site_fn)(uintptr_t)jaddr;
    Py_buffer b_sites = {0}, b_qvel = {0}, b_arms = {0}, b_trunk = {0}, b_tg = {0}, b_j = {0}, b_r = {0}, b_off = {0},
              b_jac = {0};
    PyObject *result = NULL;
    int have_targets = o_targets != Py_None;
    if (get_buf(o_sites, &b_sites, 'q', 2, 0, "sites") < 0) goto done;
    if (get_buf(o_qvel, &b_qvel, 'q', NJ, 0, "qvel_joints") < 0) goto done;
    if (get_buf(o_arms, &b_arms, 'q', 10, 0, "arm_joints") < 0) goto done;
    if (get_buf(o_trunk, &b_trunk, 'q', 0, 0, "trunk") < 0) goto done;
    if (have_targets && get_buf(o_targets, &b_tg, 'd', 6, 0, "targets") < 0) goto done;
    if (get_buf(o_joints, &b_j, 'd', NJ, 0, "joints") < 0) goto done;
    if (get_buf(o_ranges, &b_r, 'd', 2 * NJ, 0, "ranges") < 0) goto done;
    if (get_buf(o_off, &b_off, 'd', NJ, 1, "offset") < 0) goto done;
    if (!m || !d || !jac_site) { PyErr_SetString(PyExc_ValueError, "kernel: reach_feedback needs model, data and mj_jacSite"); goto done; }
    if (get_buf(o_jac, &b_jac, 'd', 3 * (Py_ssize_t)m->nv, 1, "jac") < 0) goto done;
    {
        const int64_t *sites = b_sites.buf, *qv = b_qvel.buf, *arms = b_arms.buf, *trunk = b_trunk.buf;
        const double *joints = b_j.buf, *ranges = b_r.buf;
        double *off = b_off.buf, *jac = b_jac.buf;
        int nt = (int)buf_len(&b_trunk), nv = m->nv;
        if (nt > RF_MAXC - 5) { PyErr_SetString(PyExc_ValueError, "kernel: reach_feedback takes at most 3 trunk joints"); goto done; }
        for (int j = 0; j < NJ; j++)
            if (qv[j] < 0 || qv[j] >= nv) { PyErr_SetString(PyExc_ValueError, "kernel: qvel_joints out of range"); goto done; }
        for (int k = 0; k < 10; k++)
            if (arms[k] < 0 || arms[k] >= NJ) { PyErr_SetString(PyExc_ValueError, "kernel: arm_joints out of range"); goto done; }
        for (int k = 0; k < nt; k++)
            if (trunk[k] < 0 || trunk[k] >= NJ) { PyErr_SetString(PyExc_ValueError, "kernel: trunk out of range"); goto done; }
        for (int a = 0; a < 2; a++)
            if (sites[a] < 0 || sites[a] >= m->nsite) { PyErr_SetString(PyExc_ValueError, "kernel: site out of range"); goto done; }
        if (!have_targets) {
            double f = 1.0 - (dt / tau_s < 1.0 ? dt / tau_s : 1.0);
            for (int j = 0; j < NJ; j++) off[j] *= f;
        } else {
            const double *tg = b_tg.buf;
            double lam2 = damping * damping;
            for (int arm = 0; arm < 2; arm++) {
                int site = (int)sites[arm];
                const int64_t *cols = arms + 5 * arm;
                jac_site(m, d, jac, NULL, site);
                double J[3 * RF_MAXC], err[3], x[3], step[5];
                for (int r = 0; r < 3; r++) {
                    for (int k = 0; k < 5; k++) J[r * RF_MAXC + k] = jac[r * nv + qv[cols[k]]];
                    err[r] = tg[3 * arm + r] - d->site_xpos[3 * site + r];
                }
                if (!rf_solve3(J, 5, lam2, err, x)) { PyErr_SetString(PyExc_ArithmeticError, "kernel: singular reach system"); goto done; }
                rf_back(J, 5, x, step);
                int clamped[5], nclamped = 0;
                for (int k = 0; k < 5; k++) {
                    int c = (int)cols[k];
                    double q = joints[c] + off[c];
                    clamped[k] = (q <= ranges[2 * c] + 1e-9 && step[k] < 0) || (q >= ranges[2 * c + 1] - 1e-9 && step[k] > 0);
                    nclamped += clamped[k];
                }
                int stalled = 0;
                if (arm == tool && stall > 0.0) {
                    double rr = 0.0, ee = 0.0;
                    for (int r = 0; r < 3; r++) {
                        double js = 0.0;
                        for (int k = 0; k < 5; k++) js += J[r * RF_MAXC + k] * step[k];
                        double res = err[r] - js;
                        rr += res * res;
                        ee += err[r] * err[r];
                    }
                    stalled = rr > 0.25 * ee && ee < stall * stall;
                }
                if ((nclamped > 0 && nclamped < 5) || stalled) {
                    double S[3 * RF_MAXC], sol[RF_MAXC];
                    int n = 0;
                    for (int k = 0; k < 5; k++)
                        if (!clamped[k]) { for (int r = 0; r < 3; r++) S[r * RF_MAXC + n] = J[r * RF_MAXC + k]; n++; }
                    int nfree = n;
                    if (arm == tool)
                        for (int t = 0; t < nt; t++) { for (int r = 0; r < 3; r++) S[r * RF_MAXC + n] = jac[r * nv + qv[trunk[t]]]; n++; }
                    if (!rf_solve3(S, n, lam2, err, x)) { PyErr_SetString(PyExc_ArithmeticError, "kernel: singular reach system"); goto done; }
                    rf_back(S, n, x, sol);
                    for (int k = 0, f = 0; k < 5; k++) step[k] = clamped[k] ? 0.0 : sol[f++];
                    if (arm == tool)
                        for (int t = 0; t < nt; t++) off[trunk[t]] += gain * dt * sol[nfree + t];
                }
                for (int k = 0; k < 5; k++) off[cols[k]] += gain * dt * step[k];
            }
            for (int j = 0; j < NJ; j++) {
                double v = joints[j] + off[j], lo = ranges[2 * j], hi = ranges[2 * j + 1];
                v = v < lo ? lo : v;
                v = v > hi ? hi : v;
                off[j] = v - joints[j];
            }
        }
    }
    result = Py_None;
    Py_INCREF(result);
done:
    if (b_sites.obj) PyBuffer_Release(&b_sites);
    if (b_qvel.obj) PyBuffer_Release(&b_qvel);
    if (b_arms.obj) PyBuffer_Release(&b_arms);
    if (b_trunk.obj) PyBuffer_Release(&b_trunk);
    if (b_tg.obj) PyBuffer_Release(&b_tg);
    if (b_j.obj) PyBuffer_Release(&b_j);
    if (b_r.obj) PyBuffer_Release(&b_r);
    if (b_off.obj) PyBuffer_Release(&b_off);
    if (b_jac.obj) PyBuffer_Release(&b_jac);
    return result;
}

static PyMethodDef module_methods[] = {
    {"features", py_features, METH_VARARGS,
     "features(xpos, xmat, qpos, qvel, site_xpos, roots, qpos_idx, qvel_idx, ee_idx, targets|None, out)."},
    {"step_batch", py_step_batch, METH_VARARGS,
     "step_batch(steps, sims, mj_step, substeps, actions, obs, rewards, terminated, truncated, n_threads) -> infos."},
    {"reach_feedback", py_reach_feedback, METH_VARARGS,
     "reach_feedback(model, data, mj_jacSite, sites, qvel_joints, arm_joints, trunk, targets|None, joints, ranges, "
     "offset, jac, gain, damping, dt, tau_s, tool, stall_m): ReachFeedback.apply's offset update, in place."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "workers._kernel", "Native world step kernel.", -1, module_methods};

PyMODINIT_FUNC PyInit__kernel(void) {
    if (PyType_Ready(&WorldType) < 0 || PyType_Ready(&SkillStepType) < 0) return NULL;
    PyObject *mod = PyModule_Create(&module);
    if (!mod) return NULL;
    Py_INCREF(&WorldType);
    Py_INCREF(&SkillStepType);
    if (PyModule_AddObject(mod, "World", (PyObject *)&WorldType) < 0 ||
        PyModule_AddObject(mod, "SkillStep", (PyObject *)&SkillStepType) < 0 ||
        PyModule_AddIntConstant(mod, "NUM_JOINTS", NJ) < 0 || PyModule_AddIntConstant(mod, "OBS_DIM", OBS_DIM) < 0 ||
        PyModule_AddIntConstant(mod, "TASK_DIM", TASK_DIM) < 0 ||
        PyModule_AddIntConstant(mod, "MJ_HEADER_VERSION", mjVERSION_HEADER) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
