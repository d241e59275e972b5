/* The arrays the compiled modules take, through the buffer protocol: C-contiguous, of a format and item size. */
#ifndef MOBIKA_BUFFERS_H
#define MOBIKA_BUFFERS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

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

/* Get count arrays by get_array, the i-th of ndims[i] dimensions, writable where writable[i]; returns how many
 * were got (count unless one failed: the error is set), all to be released by release_arrays. */
static int get_arrays(PyObject *const *objs, Py_buffer *views, int count, const char *const *names,
                      const char *const *formats, const Py_ssize_t *sizes, const int *ndims, const int *writable)
{
    int got = 0;
    while (got < count && get_array(objs[got], &views[got], names[got], formats[got], sizes[got], ndims[got],
                                    writable[got]) == 0)
        got++;
    return got;
}

static void release_arrays(Py_buffer *views, int got)
{
    while (got--)
        PyBuffer_Release(&views[got]);
}

#endif
