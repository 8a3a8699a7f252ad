# SPDX-License-Identifier: MIT
"""Read and write KSK streams (skeleton .ksk, feature .ksf, model .ksm)
as NumPy arrays, through libksk (the C library of kskel) and ctypes.

The format is libksk's: this module only moves its frames into arrays
and back, so a stream written here is the one the C tools would write.

Example (the tests run it)::

    import ksk
    take = ksk.read('take.ksk')        # a Skeleton
    print(take.joints.shape, take.joint_names[0], take.rate)

Lengths are millimetres and times microseconds, as in ksk(5).
"""

import ctypes
import ctypes.util
import math
import os

import numpy as np

__all__ = ['Skeleton', 'Feature', 'Model', 'KskError', 'read', 'read_skeleton',
           'read_feature', 'read_model', 'write', 'write_skeleton', 'write_feature',
           'library_version']

MAX_JOINTS = 64
MAX_VIEWS = 4
MAX_DIMS = 4
KIND_SKELETON, KIND_FEATURE, KIND_MODEL = 1, 2, 3
F_TIME, F_STATE, F_CONF, F_FLOOR, F_LABELS = 1, 2, 4, 8, 16
SPACES = {'camera': 0, 'world': 1, 'root': 2}
STATE_TRACKED = 2


class KskError(Exception):
    """A stream could not be read or written; the message says where."""


class _View(ctypes.Structure):
    _fields_ = [('state', ctypes.c_int32), ('user', ctypes.c_uint32),
                ('joint', (ctypes.c_float * 3) * MAX_JOINTS),
                ('conf', ctypes.c_float * MAX_JOINTS), ('avg_conf', ctypes.c_float),
                ('floor', ctypes.c_float * 4), ('floor_conf', ctypes.c_float)]


class _Frame(ctypes.Structure):
    _fields_ = [('index', ctypes.c_int64), ('device_us', ctypes.c_int64),
                ('host_us', ctypes.c_int64), ('segment', ctypes.c_uint32),
                ('contact', ctypes.c_int8 * 2), ('phase', ctypes.c_float),
                ('nviews', ctypes.c_int), ('view', _View * MAX_VIEWS),
                ('values', ctypes.POINTER(ctypes.c_float)), ('nvalues', ctypes.c_int)]


class _Tensor(ctypes.Structure):
    _fields_ = [('name', ctypes.c_char * 64), ('ndim', ctypes.c_int),
                ('dim', ctypes.c_uint32 * MAX_DIMS),
                ('data', ctypes.POINTER(ctypes.c_float))]


def _load():
    """libksk: $KSK_LIBRARY, the loader's search, then the lib directory
    beside this package's prefix (make install into /usr/local)."""
    names = []
    if os.environ.get('KSK_LIBRARY'):
        names.append(os.environ['KSK_LIBRARY'])
    names.append('libksk.so.0')
    found = ctypes.util.find_library('ksk')
    if found:
        names.append(found)
    here = os.path.dirname(os.path.abspath(__file__))
    # PREFIX/lib/python3/dist-packages/ksk -> PREFIX/lib
    libdir = os.path.normpath(os.path.join(here, '..', '..', '..'))
    names.append(os.path.join(libdir, 'libksk.so.0'))
    errors = []
    for n in names:
        try:
            return ctypes.CDLL(n)
        except OSError as e:
            errors.append(str(e))
    raise ImportError('ksk: cannot load libksk: ' + '; '.join(errors))


_lib = _load()
_libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)


def _sig(name, res, *args):
    f = getattr(_lib, name)
    f.restype = res
    f.argtypes = list(args)


_P = ctypes.c_void_p
_S = ctypes.c_char_p
_I = ctypes.c_int
_libc.fopen.restype = _P
_libc.fopen.argtypes = [_S, _S]
_libc.fclose.restype = _I
_libc.fclose.argtypes = [_P]
_libc.fflush.restype = _I
_libc.fflush.argtypes = [_P]
for _n, _r, _a in [
        ('ksk_version', _S, []), ('ksk_strerror', _S, [_I]),
        ('ksk_header_new', _P, [_I]), ('ksk_header_free', None, [_P]),
        ('ksk_header_kind', _I, [_P]), ('ksk_header_space', _I, [_P]),
        ('ksk_header_set_space', _I, [_P, _I]), ('ksk_header_fields', ctypes.c_uint, [_P]),
        ('ksk_header_set_fields', _I, [_P, ctypes.c_uint]), ('ksk_header_views', _I, [_P]),
        ('ksk_header_set_views', _I, [_P, _I]), ('ksk_header_rate', ctypes.c_double, [_P]),
        ('ksk_header_set_rate', _I, [_P, ctypes.c_double]), ('ksk_header_joints', _I, [_P]),
        ('ksk_header_joint_name', _S, [_P, _I]), ('ksk_header_joint_parent', _I, [_P, _I]),
        ('ksk_header_set_joints', _I, [_P, _I, ctypes.POINTER(_S), ctypes.POINTER(_I)]),
        ('ksk_header_set_nite_joints', _I, [_P]),
        ('ksk_header_channels', _I, [_P]), ('ksk_header_channel_name', _S, [_P, _I]),
        ('ksk_header_channel_unit', _S, [_P, _I]), ('ksk_header_add_channel', _I, [_P, _S, _S]),
        ('ksk_header_meta_count', _I, [_P]), ('ksk_header_meta_key', _S, [_P, _I]),
        ('ksk_header_meta_value', _S, [_P, _I]), ('ksk_header_set_meta', _I, [_P, _S, _S]),
        ('ksk_frame_init', None, [ctypes.POINTER(_Frame), _P]),
        ('ksk_reader_open', _P, [_P]), ('ksk_reader_header', _P, [_P]),
        ('ksk_reader_next', _I, [_P, ctypes.POINTER(_Frame)]),
        ('ksk_reader_next_tensor', _I, [_P, ctypes.POINTER(_Tensor)]),
        ('ksk_reader_error', _I, [_P]), ('ksk_reader_errmsg', _S, [_P]),
        ('ksk_reader_frame', ctypes.c_int64, [_P]), ('ksk_reader_offset', ctypes.c_uint64, [_P]),
        ('ksk_reader_close', None, [_P]),
        ('ksk_writer_open', _P, [_P, _P, ctypes.c_uint]),
        ('ksk_writer_put', _I, [_P, ctypes.POINTER(_Frame)]),
        ('ksk_writer_close', _I, [_P]), ('ksk_writer_abort', None, [_P]),
        ('ksk_writer_error', _I, [_P]), ('ksk_writer_errmsg', _S, [_P])]:
    _sig(_n, _r, *_a)


def library_version():
    """The version of the libksk loaded, e.g. '0.1'."""
    return _lib.ksk_version().decode()


def _s(b):
    return b.decode('utf-8', 'replace') if b is not None else None


class _Common:
    """What every stream has: rate (Hz, 0 = unknown), space, joint set,
    channels and metadata (a dict, in the stream's order)."""

    def _header_from(self, h):
        self.rate = _lib.ksk_header_rate(h)
        self.space = {v: k for k, v in SPACES.items()}.get(_lib.ksk_header_space(h), 'camera')
        nj = _lib.ksk_header_joints(h)
        self.joint_names = [_s(_lib.ksk_header_joint_name(h, j)) for j in range(nj)]
        self.parents = [_lib.ksk_header_joint_parent(h, j) for j in range(nj)]
        nc = _lib.ksk_header_channels(h)
        self.channels = [_s(_lib.ksk_header_channel_name(h, c)) for c in range(nc)]
        self.units = [_s(_lib.ksk_header_channel_unit(h, c)) for c in range(nc)]
        self.meta = {_s(_lib.ksk_header_meta_key(h, i)): _s(_lib.ksk_header_meta_value(h, i))
                     for i in range(_lib.ksk_header_meta_count(h))}
        self.fields = _lib.ksk_header_fields(h)
        self.views = _lib.ksk_header_views(h)


class Skeleton(_Common):
    """A skeleton stream.  Per frame (first axis F): index, device_us,
    host_us (int64), segment (uint32), contact (F, 2; -1 unknown, 0 no,
    1 yes), phase (radians, NaN unknown); per frame and view (F, V, ...):
    state, user, joints (F, V, J, 3, mm), conf (F, V, J), avg_conf,
    floor (F, V, 4) and floor_conf.  joints[:, 0] is the first view's
    frames x joints x 3.

    Built from arrays for writing: Skeleton(joints) with joints of shape
    (F, J, 3) or (F, V, J, 3); joint_names default to the 15 NiTE joints.
    """

    def __init__(self, joints=None, rate=0.0, space='camera', joint_names=None, parents=None,
                 meta=None, fields=F_TIME | F_STATE | F_CONF | F_FLOOR | F_LABELS):
        self.rate, self.space, self.fields = float(rate), space, fields
        self.joint_names, self.parents = joint_names, parents
        self.channels, self.units = [], []
        self.meta = dict(meta or {})
        if joints is None:
            return
        j = np.asarray(joints, dtype=np.float32)
        if j.ndim == 3:
            j = j[:, None]
        if j.ndim != 4 or j.shape[3] != 3:
            raise ValueError('joints must be (frames, joints, 3) or (frames, views, joints, 3)')
        n, v, nj = j.shape[:3]
        self.joints, self.views = j, v
        self.index = np.arange(n, dtype=np.int64)
        step = 1e6 / rate if rate > 0 else 0
        self.device_us = np.array([round(i * step) for i in range(n)], dtype=np.int64)
        self.host_us = self.device_us.copy()
        self.segment = np.zeros(n, np.uint32)
        self.contact = np.full((n, 2), -1, np.int8)
        self.phase = np.full(n, np.nan, np.float32)
        self.state = np.full((n, v), STATE_TRACKED, np.int32)
        self.user = np.zeros((n, v), np.uint32)
        self.conf = np.ones((n, v, nj), np.float32)
        self.avg_conf = np.ones((n, v), np.float32)
        self.floor = np.tile(np.array([0, 1, 0, 0], np.float32), (n, v, 1))
        self.floor_conf = np.zeros((n, v), np.float32)

    def __len__(self):
        return len(self.index)


class Feature(_Common):
    """A feature stream: values (F, C) float32 under channels (names) and
    units, and per frame index, device_us (the frame's time) and segment."""

    def __init__(self, values=None, channels=None, units=None, rate=0.0, space='root',
                 meta=None):
        self.rate, self.space, self.fields, self.views = float(rate), space, 0, 1
        self.joint_names, self.parents = [], []
        self.meta = dict(meta or {})
        self.channels = list(channels or [])
        self.units = list(units or ['1'] * len(self.channels))
        if values is None:
            return
        self.values = np.asarray(values, dtype=np.float32)
        if self.values.ndim != 2 or self.values.shape[1] != len(self.channels):
            raise ValueError('values must be (frames, channels) with one name per channel')
        n = len(self.values)
        self.index = np.arange(n, dtype=np.int64)
        step = 1e6 / rate if rate > 0 else 0
        self.device_us = np.array([round(i * step) for i in range(n)], dtype=np.int64)
        self.segment = np.zeros(n, np.uint32)

    def __len__(self):
        return len(self.index)


class Model(_Common):
    """A model stream: tensors, a dict of name -> float32 array in the
    stream's order, with the hyperparameters in meta and the feature layout
    in channels."""


def _fail(what, path, reader=None):
    """Raises KskError with the message the C tools print (tool_reader_error)."""
    if reader is not None:
        code = _lib.ksk_reader_error(reader)
        msg = _s(_lib.ksk_reader_errmsg(reader)) or _s(_lib.ksk_strerror(code))
        h = _lib.ksk_reader_header(reader)
        if not h:
            raise KskError('%s: header: %s' % (path, msg))
        what = 'tensor' if _lib.ksk_header_kind(h) == KIND_MODEL else 'frame'
        raise KskError('%s: %s %d: %s (at byte %d)' % (path, what, _lib.ksk_reader_frame(reader),
                                                       msg, _lib.ksk_reader_offset(reader)))
    raise KskError('%s: %s' % (path, what))


def _open(path, mode):
    p = os.fspath(path)
    fp = _libc.fopen(p.encode() if isinstance(p, str) else p, mode)
    if not fp:
        e = ctypes.get_errno()
        raise KskError('%s: %s' % (p, os.strerror(e)))
    return fp


def read(path):
    """Reads the stream at PATH: a Skeleton, Feature or Model, by its kind."""
    p = os.fspath(path)
    fp = _open(p, b'rb')
    r = None
    try:
        r = _lib.ksk_reader_open(fp)
        if not r:
            raise KskError('%s: out of memory' % p)
        h = _lib.ksk_reader_header(r)
        if not h or _lib.ksk_reader_error(r):
            _fail(None, p, r)
        kind = _lib.ksk_header_kind(h)
        if kind == KIND_MODEL:
            return _read_model(r, h, p)
        return _read_frames(r, h, p, kind)
    finally:
        if r:
            _lib.ksk_reader_close(r)
        _libc.fclose(fp)


def _read_frames(r, h, p, kind):
    s = Skeleton() if kind == KIND_SKELETON else Feature()
    s._header_from(h)
    nj, v, nc = len(s.joint_names), s.views, len(s.channels)
    f = _Frame()
    _lib.ksk_frame_init(ctypes.byref(f), h)
    rows = []
    vals = []
    while True:
        rc = _lib.ksk_reader_next(r, ctypes.byref(f))
        if rc == 0:
            break
        if rc < 0:
            _fail(None, p, r)
        rows.append(bytes(f))
        if kind == KIND_FEATURE:
            vals.append(np.ctypeslib.as_array(f.values, (nc,)).copy() if nc else
                        np.zeros(0, np.float32))
    # The frames as one structured array over the C structs' bytes.
    dt = np.dtype({'names': [n for n, _ in _Frame._fields_],
                   'formats': [np.dtype(ctypes.c_int64), np.dtype(ctypes.c_int64),
                               np.dtype(ctypes.c_int64), np.dtype(ctypes.c_uint32),
                               np.dtype((np.int8, 2)), np.dtype(np.float32), np.dtype(np.int32),
                               np.dtype((np.dtype({'names': [n for n, _ in _View._fields_],
                                                   'formats': ['<i4', '<u4', ('<f4', (MAX_JOINTS, 3)),
                                                               ('<f4', MAX_JOINTS), '<f4', ('<f4', 4), '<f4'],
                                                   'offsets': [getattr(_View, n).offset for n, _ in _View._fields_],
                                                   'itemsize': ctypes.sizeof(_View)}), MAX_VIEWS)),
                               np.dtype(np.uintp), np.dtype(np.int32)],
                   'offsets': [getattr(_Frame, n).offset for n, _ in _Frame._fields_],
                   'itemsize': ctypes.sizeof(_Frame)})
    a = np.frombuffer(b''.join(rows), dtype=dt)
    s.index = a['index'].copy()
    s.device_us = a['device_us'].copy()
    s.segment = a['segment'].copy()
    if kind == KIND_FEATURE:
        s.values = np.array(vals, dtype=np.float32).reshape(len(rows), nc)
        return s
    s.host_us = a['host_us'].copy()
    s.contact = a['contact'].copy()
    s.phase = a['phase'].copy()
    vw = a['view'][:, :v]
    s.state = vw['state'].copy()
    s.user = vw['user'].copy()
    s.joints = vw['joint'][:, :, :nj].copy()
    s.conf = vw['conf'][:, :, :nj].copy()
    s.avg_conf = vw['avg_conf'].copy()
    s.floor = vw['floor'].copy()
    s.floor_conf = vw['floor_conf'].copy()
    return s


def _read_model(r, h, p):
    m = Model()
    m._header_from(h)
    m.tensors = {}
    t = _Tensor()
    while True:
        rc = _lib.ksk_reader_next_tensor(r, ctypes.byref(t))
        if rc == 0:
            return m
        if rc < 0:
            _fail(None, p, r)
        shape = tuple(t.dim[i] for i in range(t.ndim))
        n = int(np.prod(shape)) if shape else 1
        data = np.ctypeslib.as_array(t.data, (n,)).copy() if n else np.zeros(0, np.float32)
        m.tensors[t.name.decode()] = data.reshape(shape)


def read_skeleton(path):
    """Reads a skeleton stream; KskError if PATH holds another kind."""
    return _kind(read(path), Skeleton, path)


def read_feature(path):
    """Reads a feature stream; KskError if PATH holds another kind."""
    return _kind(read(path), Feature, path)


def read_model(path):
    """Reads a model stream; KskError if PATH holds another kind."""
    return _kind(read(path), Model, path)


def _kind(s, cls, path):
    if not isinstance(s, cls):
        raise KskError('%s: is a %s stream, expected a %s stream'
                       % (os.fspath(path), type(s).__name__.lower(), cls.__name__.lower()))
    return s


def _check(rc, what):
    if rc < 0:
        raise KskError('%s: %s' % (what, _s(_lib.ksk_strerror(rc))))
    return rc


def _header(s, kind):
    h = _lib.ksk_header_new(kind)
    if not h:
        raise MemoryError
    try:
        _check(_lib.ksk_header_set_space(h, SPACES[s.space]), 'space')
        _check(_lib.ksk_header_set_rate(h, float(s.rate)), 'rate')
        if kind == KIND_SKELETON:
            _check(_lib.ksk_header_set_fields(h, s.fields), 'fields')
            _check(_lib.ksk_header_set_views(h, s.views), 'views')
        names = s.joint_names
        if kind == KIND_SKELETON and names is None:
            _check(_lib.ksk_header_set_nite_joints(h), 'joints')
        elif names:
            par = s.parents if s.parents is not None else [-1] * len(names)
            cn = (_S * len(names))(*[n.encode() for n in names])
            cp = (_I * len(names))(*par)
            _check(_lib.ksk_header_set_joints(h, len(names), cn, cp), 'joint set')
        for n, u in zip(s.channels, s.units):
            _check(_lib.ksk_header_add_channel(h, n.encode(), u.encode()), 'channel %r' % n)
        for k, v in s.meta.items():
            _check(_lib.ksk_header_set_meta(h, k.encode(), v.encode()), 'metadata %r' % k)
    except Exception:
        _lib.ksk_header_free(h)
        raise
    return h


def _write(path, s, kind, deflate):
    """Writes to a temporary file beside PATH, renamed at the end, so a
    failed write leaves nothing behind (as the C tools do)."""
    p = os.fspath(path)
    tmp = '%s.tmp%d' % (p, os.getpid())
    h = _header(s, kind)
    fp = w = None
    try:
        fp = _open(tmp, b'wb')
        w = _lib.ksk_writer_open(fp, h, 1 if deflate else 0)
        if not w or _lib.ksk_writer_error(w):
            raise KskError('%s: %s' % (p, _s(_lib.ksk_writer_errmsg(w)) if w else 'out of memory'))
        f = _Frame()
        _lib.ksk_frame_init(ctypes.byref(f), h)
        n = len(s.index)
        if kind == KIND_FEATURE:
            vals = np.ascontiguousarray(s.values, dtype=np.float32)
            f.nvalues = vals.shape[1]
        for i in range(n):
            f.index = int(s.index[i])
            f.device_us = int(s.device_us[i])
            f.segment = int(s.segment[i])
            if kind == KIND_FEATURE:
                f.values = vals[i].ctypes.data_as(ctypes.POINTER(ctypes.c_float))
            else:
                f.host_us = int(s.host_us[i])
                f.contact[0], f.contact[1] = int(s.contact[i, 0]), int(s.contact[i, 1])
                f.phase = float(s.phase[i])
                f.nviews = s.views
                for v in range(s.views):
                    fv = f.view[v]
                    fv.state = int(s.state[i, v])
                    fv.user = int(s.user[i, v])
                    ctypes.memmove(fv.joint, np.ascontiguousarray(s.joints[i, v], np.float32).ctypes.data,
                                   12 * s.joints.shape[2])
                    ctypes.memmove(fv.conf, np.ascontiguousarray(s.conf[i, v], np.float32).ctypes.data,
                                   4 * s.conf.shape[2])
                    fv.avg_conf = float(s.avg_conf[i, v])
                    for k in range(4):
                        fv.floor[k] = float(s.floor[i, v, k])
                    fv.floor_conf = float(s.floor_conf[i, v])
            if _lib.ksk_writer_put(w, ctypes.byref(f)) < 0:
                raise KskError('%s: frame %d: %s' % (p, i, _s(_lib.ksk_writer_errmsg(w))))
        rc = _lib.ksk_writer_close(w)
        w = None
        if rc < 0:
            raise KskError('%s: %s' % (p, _s(_lib.ksk_strerror(rc))))
        if _libc.fclose(fp) != 0:
            fp = None
            raise KskError('%s: %s' % (p, os.strerror(ctypes.get_errno())))
        fp = None
        os.rename(tmp, p)
    except BaseException:
        if w:
            _lib.ksk_writer_abort(w)
        if fp:
            _libc.fclose(fp)
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        _lib.ksk_header_free(h)


def write_skeleton(path, s, deflate=False):
    """Writes Skeleton S to PATH (deflate: compress frame chunks)."""
    _write(path, s, KIND_SKELETON, deflate)


def write_feature(path, s, deflate=False):
    """Writes Feature S to PATH (deflate: compress frame chunks)."""
    _write(path, s, KIND_FEATURE, deflate)


def write(path, s, deflate=False):
    """Writes a Skeleton or Feature to PATH."""
    if isinstance(s, Skeleton):
        write_skeleton(path, s, deflate)
    elif isinstance(s, Feature):
        write_feature(path, s, deflate)
    else:
        raise TypeError('ksk.write: a Skeleton or Feature, not %s' % type(s).__name__)
