/* CRC-8/SAE-J1850 of the cyclic PDOs, as a CPython extension module (hardware.canbus.crc8_c).
 *
 * Polynomial 0x1D, final XOR 0xFF; the register starts from the caller's value (the CRC of
 * the data ID, hardware.canbus.integrity.crc8_start). The same table-driven loop as the
 * reference integrity.crc8, without the interpreter per byte: called with METH_FASTCALL,
 * about 0.1 us per frame where the Python loop takes 1.2 us (13 bytes).
 *
 *   crc8(start, data, length) -> int   CRC of data[:length] (any bytes-like object)
 *   seal(buffer, start, offset) -> bytes
 *       writes the CRC of buffer[:offset] into buffer[offset] (a bytearray) and returns the
 *       whole buffer as bytes: the payload of a frame, in one call.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#define CRC8_POLYNOMIAL 0x1D
#define CRC8_FINAL_XOR 0xFF

static uint8_t crc8_table[256];

static void fill_table(void) {
    for (int byte = 0; byte < 256; byte++) {
        uint8_t crc = (uint8_t)byte;
        for (int bit = 0; bit < 8; bit++)
            crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ CRC8_POLYNOMIAL) : (uint8_t)(crc << 1);
        crc8_table[byte] = crc;
    }
}

static uint8_t crc8_over(uint8_t crc, const uint8_t *data, Py_ssize_t length) {
    for (Py_ssize_t i = 0; i < length; i++)
        crc = crc8_table[crc ^ data[i]];
    return (uint8_t)(crc ^ CRC8_FINAL_XOR);
}

/* A register value 0..255 from a Python int; -1 with an exception set otherwise. */
static int register_of(PyObject *value) {
    long start = PyLong_AsLong(value);
    if (start == -1 && PyErr_Occurred())
        return -1;
    if (start < 0 || start > 255) {
        PyErr_Format(PyExc_ValueError, "the CRC register must be 0..255, not %ld", start);
        return -1;
    }
    return (int)start;
}

static PyObject *crc8(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    (void)module;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "crc8(start, data, length) takes 3 arguments");
        return NULL;
    }
    int start = register_of(args[0]);
    if (start < 0)
        return NULL;
    Py_ssize_t length = PyLong_AsSsize_t(args[2]);
    if (length == -1 && PyErr_Occurred())
        return NULL;
    Py_buffer view;
    if (PyObject_GetBuffer(args[1], &view, PyBUF_SIMPLE) < 0)
        return NULL;
    if (length < 0 || length > view.len) {
        PyErr_Format(PyExc_ValueError, "length %zd is outside the data's 0..%zd bytes", length,
                     view.len);
        PyBuffer_Release(&view);
        return NULL;
    }
    uint8_t crc = crc8_over((uint8_t)start, (const uint8_t *)view.buf, length);
    PyBuffer_Release(&view);
    return PyLong_FromLong(crc);
}

static PyObject *seal(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    (void)module;
    if (nargs != 3 || !PyByteArray_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "seal(buffer: bytearray, start, offset) takes 3 arguments");
        return NULL;
    }
    int start = register_of(args[1]);
    if (start < 0)
        return NULL;
    Py_ssize_t offset = PyLong_AsSsize_t(args[2]);
    if (offset == -1 && PyErr_Occurred())
        return NULL;
    Py_ssize_t size = PyByteArray_GET_SIZE(args[0]);
    if (offset < 0 || offset >= size) {
        PyErr_Format(PyExc_ValueError, "CRC offset %zd is outside the %zd-byte buffer", offset,
                     size);
        return NULL;
    }
    uint8_t *data = (uint8_t *)PyByteArray_AS_STRING(args[0]);
    data[offset] = crc8_over((uint8_t)start, data, offset);
    return PyBytes_FromStringAndSize((const char *)data, size);
}

static PyMethodDef crc8_methods[] = {
    {"crc8", (PyCFunction)(void (*)(void))crc8, METH_FASTCALL,
     "crc8(start, data, length): CRC-8/SAE-J1850 of data[:length] from register start."},
    {"seal", (PyCFunction)(void (*)(void))seal, METH_FASTCALL,
     "seal(buffer, start, offset): write the CRC of buffer[:offset] at buffer[offset], "
     "return bytes(buffer)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef crc8_module = {
    PyModuleDef_HEAD_INIT, "exo_crc8", "CRC-8/SAE-J1850 of the cyclic PDOs.", -1, crc8_methods,
};

PyMODINIT_FUNC PyInit_exo_crc8(void) {
    fill_table();
    return PyModule_Create(&crc8_module);
}
