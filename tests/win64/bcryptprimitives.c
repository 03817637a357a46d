/*
 * A stand-in for Windows' bcryptprimitives.dll, for the Wine prefix of the tests only (never
 * inside an FMU). Rust's standard library (1.78 and later) draws its random numbers from
 * ProcessPrng, which every Windows 10+ has in bcryptprimitives.dll but Debian 12's Wine 8.0
 * lacks: without this file no Rust DLL loads there (error 126). It fills the buffer from
 * RtlGenRandom (advapi32's SystemFunction036), which Wine has.
 *
 * Build: x86_64-w64-mingw32-gcc -shared -O2 -o bcryptprimitives.dll bcryptprimitives.c -ladvapi32
 */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length)
{
    while (length > 0) {
        ULONG chunk = length > 0x7fffffff ? 0x7fffffff : (ULONG)length;
        if (!SystemFunction036(data, chunk))
            return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
