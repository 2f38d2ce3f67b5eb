/*
 * What differs between a POSIX and a Windows FMI host, for the C masters in this folder:
 * loading an FMU's binary and finding its functions (dlopen/dlsym or
 * LoadLibraryA/GetProcAddress), the absolute path of a folder, the file URI of its
 * resources, and the FMI platform folder and suffix of the binary (binaries/linux64/ and
 * .so, binaries/win64/ and .dll, binaries/darwin64/ and .dylib). Include it before any
 * other header.
 *
 * On Windows it asks mingw-w64 for its C99 printf family (__USE_MINGW_ANSI_STDIO), so that
 * "%.17g" prints the same digits as glibc does on every Windows C runtime.
 */
#ifndef FMI2_PLATFORM_H
#define FMI2_PLATFORM_H

#ifdef _WIN32
#define __USE_MINGW_ANSI_STDIO 1
#include <windows.h>
#else
#define _XOPEN_SOURCE 700
#include <dlfcn.h>
#endif
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef PATH_MAX
#define PATH_MAX 4096
#endif

#if defined(_WIN32)
#define FMI2_PLATFORM "win64"
#define FMI2_SUFFIX ".dll"
#elif defined(__APPLE__)
#define FMI2_PLATFORM "darwin64"
#define FMI2_SUFFIX ".dylib"
#else
#define FMI2_PLATFORM "linux64"
#define FMI2_SUFFIX ".so"
#endif

/* The loaded binary of an FMU, NULL if it did not load (library_error says why). */
static void *library_open(const char *path) {
#ifdef _WIN32
    return (void *)LoadLibraryA(path);
#else
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
}

static const char *library_error(void) {
#ifdef _WIN32
    static char text[64];
    snprintf(text, sizeof text, "LoadLibrary error %lu", (unsigned long)GetLastError());
    return text;
#else
    return dlerror();
#endif
}

/* The address of the function `name` in `library`, NULL if it has none. */
static void *library_symbol(void *library, const char *name) {
#ifdef _WIN32
    return (void *)GetProcAddress((HMODULE)library, name);
#else
    return dlsym(library, name);
#endif
}

static void library_close(void *library) {
#ifdef _WIN32
    FreeLibrary((HMODULE)library);
#else
    dlclose(library);
#endif
}

/* The absolute path of the existing folder `path` into `out` (PATH_MAX bytes); 0 if none. */
static int absolute_path(const char *path, char *out) {
#ifdef _WIN32
    DWORD attributes = GetFileAttributesA(path);
    return attributes != INVALID_FILE_ATTRIBUTES && _fullpath(out, path, PATH_MAX) != NULL;
#else
    return realpath(path, out) != NULL;
#endif
}

/* The file URI of the folder `dir`/resources: file:///home/x/resources,
 * file:///C:/x/resources (backslashes as slashes), spaces as %20. */
static void resources_uri(const char *dir, char *out, size_t size) {
    size_t n = (size_t)snprintf(out, size, "file://%s", dir[0] == '/' ? "" : "/");
    for (const char *c = dir; *c && n + 4 < size; c++) {
        if (*c == ' ') n += (size_t)snprintf(out + n, 4, "%%20");
        else out[n++] = *c == '\\' ? '/' : *c;
    }
    out[n] = '\0';
    strncat(out, "/resources", size - strlen(out) - 1);
}

#endif
