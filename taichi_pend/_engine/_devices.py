"""What device an arch runs on: its name, whether it is a software device, whether it has 64-bit
floats.  Taichi reports none of this, so the Vulkan device is asked through the Vulkan loader
itself (``ctypes``, no extra dependency), with the choice rule Taichi 1.7 applies, and a CUDA
device's name through the CUDA driver library.  Nothing here starts Taichi.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import os
import platform
from pathlib import Path

__all__ = ["Device", "LOOP_LIMITS", "cpu_device", "cpu_features", "cuda_device", "vulkan_device",
           "vulkan_devices"]

#: VkPhysicalDeviceType, as the Vulkan specification numbers it
_DEVICE_TYPES = {0: "other", 1: "integrated GPU", 2: "discrete GPU", 3: "virtual GPU", 4: "CPU"}
#: indices of VkBool32 members of VkPhysicalDeviceFeatures (the specification's order)
_WIDE_LINES, _SHADER_FLOAT64, _SHADER_INT64 = 15, 39, 40
_QUEUE_COMPUTE_BIT = 0x2
_LOADER_NAMES = ("libvulkan.so.1", "libvulkan.so", "vulkan-1.dll", "libvulkan.1.dylib", "libMoltenVK.dylib")
#: Devices (by the start of their name) that end a kernel thread's loops after this many
#: iterations in all, silently.  Mesa's llvmpipe (lavapipe's compiler, gallivm) keeps one
#: counter per shader invocation, shared by every loop and not reset when a loop is entered
#: again (LP_MAX_TGSI_LOOP_ITERATIONS, 65535): on lavapipe a direct-method launch of 1500 steps at
#: N = 20 (43 iterations a step, 64,500 in all) matched the CPU, one of 1600 (68,800) did not.
#: The engine keeps each launch below it (``_layout.LOOP_BUDGET``).
LOOP_LIMITS = {"llvmpipe": 65535}


@dataclasses.dataclass(frozen=True)
class Device:
    """The device kernels run on.

    arch : "cpu", "cuda" or "vulkan";  name : as its driver says ("llvmpipe (LLVM 15.0.6, 256
    bits)", a GPU's model, the CPU's model);  kind : "CPU", "GPU" (CUDA), "discrete GPU",
    "integrated GPU", "virtual GPU", "other" (Vulkan's device types);  software : a GPU
    interface implemented on the CPU (Mesa's lavapipe, SwiftShader), slower than the CPU
    backend;  float64 : 64-bit floats and integers in kernels
    (Vulkan's shaderFloat64 and shaderInt64), which every kernel needs for its phases;
    loop_limit : loop iterations after which the device ends every loop of a kernel thread,
    silently (:data:`LOOP_LIMITS`), or None;  memory : bytes of its largest device-local
    memory heap (Vulkan), or None where not asked.
    """

    arch: str
    name: str
    kind: str
    software: bool = False
    float64: bool = True
    loop_limit: int | None = None
    memory: int | None = None

    def describe(self) -> str:
        """One line: ``vulkan: llvmpipe (LLVM 15.0.6, 256 bits), a software device on the CPU``."""
        what = "a software device on the CPU" if self.software else self.kind
        extra = "" if self.float64 else ", without 64-bit floats"
        return f"{self.arch}: {self.name} ({what}{extra})"


def _cpuinfo() -> dict:
    """The first processor's entries of ``/proc/cpuinfo`` (Linux), else {}."""
    out = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, sep, value = line.partition(":")
            if not sep and out:
                break  # the end of the first processor
            out.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    return out


def cpu_device() -> Device:
    """The host CPU, by its model name (``/proc/cpuinfo`` on Linux, else ``platform``)."""
    name = _cpuinfo().get("model name") or platform.processor() or platform.machine() or "unknown CPU"
    return Device(arch="cpu", name=name, kind="CPU")


def cpu_features() -> set[str]:
    """The host CPU's feature flags (``/proc/cpuinfo``: "avx2", "avx512f", ...), empty where
    they cannot be read.  Taichi's CPU backend compiles for them (LLVM, the host's CPU)."""
    return set(_cpuinfo().get("flags", "").split())


def cuda_device() -> Device:
    """CUDA device 0 (the one Taichi uses, after ``CUDA_VISIBLE_DEVICES``), by the driver's name
    for it; "CUDA device 0" where the driver library cannot be asked."""
    name = "CUDA device 0"
    try:
        lib = ctypes.CDLL(ctypes.util.find_library("cuda") or "libcuda.so.1")
        dev = ctypes.c_int()
        buf = ctypes.create_string_buffer(256)
        if (lib.cuInit(0) == 0 and lib.cuDeviceGet(ctypes.byref(dev), 0) == 0
                and lib.cuDeviceGetName(buf, 256, dev) == 0):
            name = buf.value.decode(errors="replace")
    except (OSError, AttributeError):
        pass
    return Device(arch="cuda", name=name, kind="GPU")


class _AppInfo(ctypes.Structure):
    _fields_ = [("sType", ctypes.c_int), ("pNext", ctypes.c_void_p), ("pApplicationName", ctypes.c_char_p),
                ("applicationVersion", ctypes.c_uint32), ("pEngineName", ctypes.c_char_p),
                ("engineVersion", ctypes.c_uint32), ("apiVersion", ctypes.c_uint32)]


class _InstanceInfo(ctypes.Structure):
    _fields_ = [("sType", ctypes.c_int), ("pNext", ctypes.c_void_p), ("flags", ctypes.c_uint32),
                ("pApplicationInfo", ctypes.POINTER(_AppInfo)), ("enabledLayerCount", ctypes.c_uint32),
                ("ppEnabledLayerNames", ctypes.c_void_p), ("enabledExtensionCount", ctypes.c_uint32),
                ("ppEnabledExtensionNames", ctypes.c_void_p)]


class _Properties(ctypes.Structure):
    # the head of VkPhysicalDeviceProperties; the rest (limits, sparse properties: about 530
    # bytes) is room for the driver to write into
    _fields_ = [("apiVersion", ctypes.c_uint32), ("driverVersion", ctypes.c_uint32),
                ("vendorID", ctypes.c_uint32), ("deviceID", ctypes.c_uint32), ("deviceType", ctypes.c_int),
                ("deviceName", ctypes.c_char * 256), ("pipelineCacheUUID", ctypes.c_uint8 * 16),
                ("rest", ctypes.c_uint8 * 1024)]


class _MemoryProperties(ctypes.Structure):
    # VkPhysicalDeviceMemoryProperties: 32 memory types (flags, heap index), 16 heaps (size,
    # flags, padded to 16 bytes)
    _fields_ = [("memoryTypeCount", ctypes.c_uint32), ("memoryTypes", ctypes.c_uint32 * 64),
                ("memoryHeapCount", ctypes.c_uint32), ("memoryHeaps", ctypes.c_uint64 * 32)]


_HEAP_DEVICE_LOCAL = 0x1


class _QueueFamily(ctypes.Structure):
    _fields_ = [("queueFlags", ctypes.c_uint32), ("queueCount", ctypes.c_uint32),
                ("timestampValidBits", ctypes.c_uint32), ("granularity", ctypes.c_uint32 * 3)]


def _loader():
    names = [ctypes.util.find_library("vulkan"), *_LOADER_NAMES]
    for name in (n for n in names if n):
        try:
            return ctypes.CDLL(name)
        except OSError:
            continue
    return None


def vulkan_devices() -> list[tuple[Device, int]]:
    """Every Vulkan device the loader lists, in its order, with the score Taichi 1.7 picks the
    device by (``taichi/rhi/vulkan/vulkan_device_creator.cpp``: 1000 with a compute queue, +100
    for wide lines, +500 integrated, +1000 discrete, +100 per minor API version).  Empty without
    a Vulkan loader or device."""
    lib = _loader()
    if lib is None:
        return []
    app = _AppInfo(sType=0, pApplicationName=b"taichi-pend", apiVersion=(1 << 22))  # VK_API_VERSION_1_0
    info = _InstanceInfo(sType=1, pApplicationInfo=ctypes.pointer(app))
    instance = ctypes.c_void_p()
    lib.vkCreateInstance.restype = ctypes.c_int
    if lib.vkCreateInstance(ctypes.byref(info), None, ctypes.byref(instance)) != 0:
        return []
    found = []
    try:
        count = ctypes.c_uint32(0)
        lib.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), None)
        handles = (ctypes.c_void_p * count.value)()
        if count.value == 0 or lib.vkEnumeratePhysicalDevices(instance, ctypes.byref(count), handles) not in (0, 5):
            return []
        for handle in handles[:count.value]:
            props = _Properties()
            lib.vkGetPhysicalDeviceProperties(ctypes.c_void_p(handle), ctypes.byref(props))
            features = (ctypes.c_uint32 * 64)()
            lib.vkGetPhysicalDeviceFeatures(ctypes.c_void_p(handle), features)
            n_families = ctypes.c_uint32(0)
            lib.vkGetPhysicalDeviceQueueFamilyProperties(ctypes.c_void_p(handle), ctypes.byref(n_families), None)
            families = (_QueueFamily * n_families.value)()
            lib.vkGetPhysicalDeviceQueueFamilyProperties(ctypes.c_void_p(handle), ctypes.byref(n_families), families)
            compute = any(f.queueFlags & _QUEUE_COMPUTE_BIT for f in families)
            mem = _MemoryProperties()
            lib.vkGetPhysicalDeviceMemoryProperties(ctypes.c_void_p(handle), ctypes.byref(mem))
            heaps = [(mem.memoryHeaps[2 * i], mem.memoryHeaps[2 * i + 1] & 0xFFFFFFFF)
                     for i in range(min(mem.memoryHeapCount, 16))]
            local = [size for size, flags in heaps if flags & _HEAP_DEVICE_LOCAL]
            kind = _DEVICE_TYPES.get(props.deviceType, "other")
            score = (1000 * compute + 100 * bool(features[_WIDE_LINES]) + 500 * (props.deviceType == 1)
                     + 1000 * (props.deviceType == 2) + 100 * ((props.apiVersion >> 12) & 0x3FF))
            name = props.deviceName.decode(errors="replace")
            device = Device(arch="vulkan", name=name, kind=kind, software=props.deviceType == 4,
                            float64=bool(features[_SHADER_FLOAT64]) and bool(features[_SHADER_INT64]),
                            loop_limit=next((v for k, v in LOOP_LIMITS.items() if name.startswith(k)), None),
                            memory=int(max(local)) if local else None)
            found.append((device, score if compute else 0))
    finally:
        lib.vkDestroyInstance(instance, None)
    return found


def vulkan_device() -> Device | None:
    """The Vulkan device Taichi will run on (``TI_VISIBLE_DEVICE`` honoured as Taichi does), or
    None when there is none with a compute queue."""
    devices = vulkan_devices()
    visible = os.environ.get("TI_VISIBLE_DEVICE", "").strip()
    if visible.isdigit() and int(visible) < len(devices) and devices[int(visible)][1] > 0:
        return devices[int(visible)][0]
    best, best_score = None, 0
    for device, score in devices:
        if score > best_score:
            best, best_score = device, score
    return best
