/* The sub-pixel centroid of one blob, measured over its window: what centroid.measure_blobs
 * documents and calls. Compiled because a window holds a few hundred to a few thousand pixels:
 * in numpy each step costs a call's overhead, several times the arithmetic.
 *
 * Only the Python C API and the buffer protocol (no numpy headers): the images come in as any
 * 2-D buffers, strided views included. The window is copied into contiguous rows first, so the
 * loops over it are plain ones a compiler vectorises. Sums are in integers (weights as twice
 * their value: the background is a whole or half grey level), so exact, in any order.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct {
    Py_buffer view;
    int is_int32;  /* labels: int32 (1) or uint8 (0) */
} Image2D;

static int get_image(PyObject *object, const char *name, int allow_int32, Image2D *image) {
    if (PyObject_GetBuffer(object, &image->view, PyBUF_STRIDES | PyBUF_FORMAT) < 0) {
        return -1;
    }
    const char *format = image->view.format ? image->view.format : "B";
    /* native, or a byte order that is the host's */
    if (format[0] == '=' || format[0] == '@' || format[0] == (PY_LITTLE_ENDIAN ? '<' : '>')) {
        format++;
    }
    image->is_int32 = allow_int32 && image->view.itemsize == 4 && (format[0] == 'i' || format[0] == 'l');
    int is_uint8 = image->view.itemsize == 1 && format[0] == 'B';
    if (image->view.ndim != 2 || !(is_uint8 || image->is_int32)) {
        PyErr_Format(PyExc_ValueError, "measure_window: %s must be a 2-D %s array (got %d-D, format '%s')", name,
                     allow_int32 ? "uint8 or int32" : "uint8", image->view.ndim, format);
        PyBuffer_Release(&image->view);
        return -1;
    }
    return 0;
}

/* Columns summed in 32-bit integers, which SSE2 vectorises: a chunk's sums stay below 2^31. */
#define CHUNK 1024

typedef struct {
    Py_ssize_t width, height, pad;
    unsigned char *grey;     /* the window's grey levels, row by row */
    unsigned char *own;      /* 1 where the blob is, rows of width + 2 pad with pad zeros each side */
    unsigned char *claimed;  /* 1 where any blob is (this one or another) */
    unsigned char *support;  /* 1 within pad (a square's reach) of the blob */
    unsigned char *reach;    /* one row: 1 within pad along the row of the blob */
} Window;

/* The window (x0, y0) + (width, height) of the grey image, at (label_x0, label_y0) in the labels,
 * into contiguous rows. */
static void read_window(Window *w, const Image2D *grey, const Image2D *labels, Py_ssize_t x0, Py_ssize_t y0,
                        Py_ssize_t label_x0, Py_ssize_t label_y0, int label) {
    Py_ssize_t width = w->width, own_width = width + 2 * w->pad;
    memset(w->own, 0, own_width * w->height);
    for (Py_ssize_t i = 0; i < w->height; i++) {
        const char *grey_at = (const char *)grey->view.buf + (y0 + i) * grey->view.strides[0]
                              + x0 * grey->view.strides[1];
        const char *label_at = (const char *)labels->view.buf + (label_y0 + i) * labels->view.strides[0]
                               + label_x0 * labels->view.strides[1];
        Py_ssize_t grey_step = grey->view.strides[1], label_step = labels->view.strides[1];
        unsigned char *grey_row = w->grey + i * width, *own = w->own + i * own_width + w->pad;
        unsigned char *claimed = w->claimed + i * width;
        if (grey_step == 1) {
            memcpy(grey_row, grey_at, width);
        } else {
            for (Py_ssize_t j = 0; j < width; j++) grey_row[j] = *(const unsigned char *)(grey_at + j * grey_step);
        }
        for (Py_ssize_t j = 0; j < width; j++) {
            int32_t value;  /* (memcpy: a buffer need not be aligned) */
            if (labels->is_int32) {
                memcpy(&value, label_at + j * label_step, sizeof value);
            } else {
                value = *(const unsigned char *)(label_at + j * label_step);
            }
            own[j] = value == label;
            claimed[j] = value != 0;
        }
    }
}

/* sqrt(largest / smallest principal second moment) of the blob's pixels, each a unit square. */
static double elongation(const Window *w) {
    long long n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    Py_ssize_t own_width = w->width + 2 * w->pad;
    for (Py_ssize_t i = 0; i < w->height; i++) {
        const unsigned char *own = w->own + i * own_width + w->pad;
        long long row_n = 0, row_sx = 0, row_sxx = 0;
        for (Py_ssize_t start = 0; start < w->width; start += CHUNK) {
            int count = w->width - start < CHUNK ? (int)(w->width - start) : CHUNK, chunk_n = 0, chunk_sx = 0;
            int chunk_sxx = 0;
            for (int j = 0; j < count; j++) {
                int is_own = own[start + j];
                chunk_n += is_own; chunk_sx += is_own * j; chunk_sxx += is_own * j * j;
            }
            /* (columns start + j: shift the chunk's moments by start) */
            row_n += chunk_n; row_sx += chunk_sx + (long long)chunk_n * start;
            row_sxx += chunk_sxx + 2LL * start * chunk_sx + (long long)chunk_n * start * start;
        }
        n += row_n; sx += row_sx; sxx += row_sxx; sy += row_n * i; syy += row_n * i * i; sxy += row_sx * i;
    }
    if (n == 0) return -1.0;  /* no pixel of the blob: the caller refuses the window */
    double mean_x = (double)sx / n, mean_y = (double)sy / n;
    double a = (double)sxx / n - mean_x * mean_x + 1.0 / 12.0;
    double c = (double)syy / n - mean_y * mean_y + 1.0 / 12.0;
    double b = (double)sxy / n - mean_x * mean_y;
    double half = (a + c) / 2.0, spread = hypot(a - c, 2.0 * b) / 2.0;
    return sqrt((half + spread) / (half - spread));
}

/* support: the blob dilated by a (2 pad + 1) square, along each row, then down the columns. */
static void dilate(Window *w) {
    Py_ssize_t width = w->width, pad = w->pad, own_width = width + 2 * pad;
    memset(w->support, 0, width * w->height);
    for (Py_ssize_t i = 0; i < w->height; i++) {
        const unsigned char *own = w->own + i * own_width;  /* own[j + pad] is pixel j */
        memset(w->reach, 0, width);
        for (Py_ssize_t k = 0; k <= 2 * pad; k++)
            for (Py_ssize_t j = 0; j < width; j++) w->reach[j] |= own[j + k];
        Py_ssize_t first = i - pad < 0 ? 0 : i - pad, last = i + pad >= w->height ? w->height - 1 : i + pad;
        for (Py_ssize_t row = first; row <= last; row++) {
            unsigned char *support = w->support + row * width;
            for (Py_ssize_t j = 0; j < width; j++) support[j] |= w->reach[j];
        }
    }
}

/* The median grey level of the ring (pixels neither in the support nor in any blob): the middle
 * one of an odd count, the mean of the two middle ones of an even count; `fallback` where the ring
 * has fewer than min_ring_pixels pixels. */
static double ring_background(const Window *w, double fallback, int min_ring_pixels) {
    /* Four histograms, pixels taken in turn: the ring is often one grey level, and counts into one
     * bin wait on each other. */
    Py_ssize_t histograms[4][256] = {{0}}, histogram[256], count = 0, size = w->width * w->height;
    for (Py_ssize_t p = 0; p < size; p++) {
        if (!w->support[p] && !w->claimed[p]) {
            histograms[p & 3][w->grey[p]]++;
            count++;
        }
    }
    for (int level = 0; level < 256; level++)
        histogram[level] = histograms[0][level] + histograms[1][level] + histograms[2][level] + histograms[3][level];
    if (count == 0 || count < min_ring_pixels) return fallback;
    Py_ssize_t lower_rank = (count - 1) / 2, upper_rank = count / 2, seen = 0;
    int lower = -1, upper = -1;
    for (int level = 0; level < 256 && upper < 0; level++) {
        seen += histogram[level];
        if (lower < 0 && seen > lower_rank) lower = level;
        if (seen > upper_rank) upper = level;
    }
    return count % 2 ? (double)upper : 0.5 * (lower + upper);
}

/* Twice the mass and the first moments of max(grey - background, 0) over the support, less other
 * blobs' pixels. */
static void weighted_moments(const Window *w, int twice_background, long long sums[3]) {
    Py_ssize_t width = w->width, own_width = width + 2 * w->pad;
    sums[0] = sums[1] = sums[2] = 0;
    for (Py_ssize_t i = 0; i < w->height; i++) {
        const unsigned char *grey = w->grey + i * width, *support = w->support + i * width;
        const unsigned char *claimed = w->claimed + i * width, *own = w->own + i * own_width + w->pad;
        long long row_mass = 0, row_sum_x = 0;
        for (Py_ssize_t start = 0; start < width; start += CHUNK) {
            int count = width - start < CHUNK ? (int)(width - start) : CHUNK, chunk_mass = 0, chunk_sum_x = 0;
            for (int j = 0; j < count; j++) {
                Py_ssize_t p = start + j;
                int weight = 2 * grey[p] - twice_background;
                weight *= support[p] & (own[p] | (claimed[p] ^ 1)) & (weight > 0);
                chunk_mass += weight; chunk_sum_x += weight * j;
            }
            row_mass += chunk_mass; row_sum_x += chunk_sum_x + (long long)chunk_mass * start;
        }
        sums[0] += row_mass; sums[1] += row_sum_x; sums[2] += row_mass * i;
    }
}

static PyObject *measure_window(PyObject *self, PyObject *args) {
    PyObject *grey_object, *labels_object;
    int origin_x, origin_y, label, x0, y0, x1, y1, pad, min_ring_pixels;
    double image_background;
    if (!PyArg_ParseTuple(args, "OO(ii)i(iiii)idi", &grey_object, &labels_object, &origin_x, &origin_y, &label,
                          &x0, &y0, &x1, &y1, &pad, &image_background, &min_ring_pixels)) {
        return NULL;
    }
    Image2D grey, labels;
    if (get_image(grey_object, "grey", 0, &grey) < 0) return NULL;
    if (get_image(labels_object, "labels", 1, &labels) < 0) {
        PyBuffer_Release(&grey.view);
        return NULL;
    }
    PyObject *result = NULL;
    unsigned char *buffer = NULL;
    /* (in Py_ssize_t: an int origin far off would wrap the differences) */
    Py_ssize_t width = (Py_ssize_t)x1 - x0, height = (Py_ssize_t)y1 - y0;
    Py_ssize_t label_x0 = (Py_ssize_t)x0 - origin_x, label_y0 = (Py_ssize_t)y0 - origin_y;
    if (width <= 0 || height <= 0) {
        PyErr_Format(PyExc_ValueError, "measure_window: window (%d, %d, %d, %d) is empty", x0, y0, x1, y1);
        goto done;
    }
    if (x0 < 0 || y0 < 0 || x1 > grey.view.shape[1] || y1 > grey.view.shape[0] || label_x0 < 0 || label_y0 < 0
        || label_x0 + width > labels.view.shape[1] || label_y0 + height > labels.view.shape[0]) {
        PyErr_Format(PyExc_ValueError, "measure_window: window (%d, %d, %d, %d) is outside the grey image "
                     "(%zd x %zd) or the labels (%zd x %zd at (%d, %d))", x0, y0, x1, y1, grey.view.shape[1],
                     grey.view.shape[0], labels.view.shape[1], labels.view.shape[0], origin_x, origin_y);
        goto done;
    }
    if (label <= 0 || pad < 0 || min_ring_pixels < 1) {
        PyErr_Format(PyExc_ValueError, "measure_window: label (%d) and min_ring_pixels (%d) must be at least 1, "
                     "pad (%d) at least 0", label, min_ring_pixels, pad);
        goto done;
    }
    if (!(2.0 * image_background == floor(2.0 * image_background) && fabs(image_background) <= 255)) {
        PyObject *value = PyFloat_FromDouble(image_background);
        if (value != NULL) {
            PyErr_Format(PyExc_ValueError, "measure_window: image_background must be a whole or half grey level "
                         "in [-255, 255], got %R", value);
            Py_DECREF(value);
        }
        goto done;
    }
    if (pad > width + height) pad = (int)(width + height);  /* (a wider reach covers no more of the window) */
    Py_ssize_t size = width * height, own_size = (width + 2 * pad) * height;
    buffer = PyMem_Malloc(3 * size + own_size + width);
    if (buffer == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    Window window = {width, height, pad, buffer, buffer + size, buffer + size + own_size,
                     buffer + 2 * size + own_size, buffer + 3 * size + own_size};
    read_window(&window, &grey, &labels, x0, y0, label_x0, label_y0, label);
    double aspect = elongation(&window);
    if (aspect < 0) {
        PyErr_Format(PyExc_ValueError, "measure_window: no pixel of label %d in window (%d, %d, %d, %d)", label,
                     x0, y0, x1, y1);
        goto done;
    }
    dilate(&window);
    double background = ring_background(&window, image_background, min_ring_pixels);
    long long sums[3];
    weighted_moments(&window, (int)(2.0 * background), sums);
    double mass = sums[0] / 2.0, nan = Py_NAN;
    /* A zero mass needs a fixed threshold below the image's median; such a blob's centroid is NaN. */
    double u = mass > 0 ? x0 + 0.5 + (sums[1] / 2.0) / mass : nan;
    double v = mass > 0 ? y0 + 0.5 + (sums[2] / 2.0) / mass : nan;
    result = Py_BuildValue("(ddddd)", u, v, mass, background, aspect);
done:
    PyMem_Free(buffer);
    PyBuffer_Release(&grey.view);
    PyBuffer_Release(&labels.view);
    return result;
}

static PyMethodDef methods[] = {
    {"measure_window", measure_window, METH_VARARGS,
     "measure_window(grey, labels, origin, label, window, pad, image_background, min_ring_pixels)\n"
     "-> (u, v, mass, background, aspect): see uvs_plugins.white_blobs.centroid.measure_blobs."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_centroid", NULL, -1, methods};

PyMODINIT_FUNC PyInit__centroid(void) { return PyModule_Create(&module); }
