// Every OpenSSL function ncs calls (AES-CMAC for the control plane and CAN, the DDS
// Security PKI), defined here as a forward to libcrypto opened with dlopen on first use.
// `ncs design`, `ncs sim` and campaigns never sign anything, and loading libcrypto was up to
// a millisecond of their start-up.
//
// Each definition repeats OpenSSL's declaration, so the compiler checks that the signatures
// agree; a function ncs starts to use without adding it here is a link error.
#include <openssl/bio.h>
#include <openssl/crypto.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/opensslv.h>
#include <openssl/params.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdarg>
#include <cstring>
#include <stdexcept>

#include "ncs/transport/shared_library.hpp"

static_assert(OPENSSL_VERSION_MAJOR == 3, "libcrypto.so.3 is OpenSSL 3's soname");

namespace ncs::transport {

namespace {

#define NCS_OPENSSL_FUNCTIONS(X)      \
  X(ASN1_INTEGER_set_uint64)          \
  X(BIO_free_all)                     \
  X(BIO_new_file)                     \
  X(BIO_new_mem_buf)                  \
  X(CRYPTO_memcmp)                    \
  X(ERR_error_string_n)               \
  X(ERR_get_error)                    \
  X(EVP_MAC_CTX_free)                 \
  X(EVP_MAC_CTX_new)                  \
  X(EVP_MAC_fetch)                    \
  X(EVP_MAC_final)                    \
  X(EVP_MAC_free)                     \
  X(EVP_MAC_init)                     \
  X(EVP_MAC_update)                   \
  X(EVP_PKEY_Q_keygen)                \
  X(EVP_PKEY_free)                    \
  X(EVP_sha256)                       \
  X(OSSL_PARAM_construct_utf8_string) \
  X(PEM_read_bio_PrivateKey)          \
  X(PEM_read_bio_X509)                \
  X(PEM_write_bio_PrivateKey)         \
  X(PEM_write_bio_X509)               \
  X(PKCS7_free)                       \
  X(PKCS7_sign)                       \
  X(RAND_bytes)                       \
  X(SMIME_write_PKCS7)                \
  X(X509V3_EXT_conf_nid)              \
  X(X509_EXTENSION_free)              \
  X(X509_NAME_add_entry_by_txt)       \
  X(X509_add_ext)                     \
  X(X509_free)                        \
  X(X509_get_serialNumber)            \
  X(X509_get_subject_name)            \
  X(X509_getm_notAfter)               \
  X(X509_getm_notBefore)              \
  X(X509_gmtime_adj)                  \
  X(X509_new)                         \
  X(X509_set_issuer_name)             \
  X(X509_set_pubkey)                  \
  X(X509_set_version)                 \
  X(X509_sign)

struct OpensslFunctions {
#define NCS_OPENSSL_POINTER(name) decltype(&::name) name = nullptr;
  NCS_OPENSSL_FUNCTIONS(NCS_OPENSSL_POINTER)
#undef NCS_OPENSSL_POINTER
};

constexpr const char* kSoname = "libcrypto.so.3";
constexpr const char* kWhat = "OpenSSL";

OpensslFunctions open_openssl() {
  SharedLibrary library(kSoname, kWhat);
  OpensslFunctions f;
#define NCS_OPENSSL_RESOLVE(name) \
  f.name = reinterpret_cast<decltype(f.name)>(library.symbol(#name));
  NCS_OPENSSL_FUNCTIONS(NCS_OPENSSL_RESOLVE)
#undef NCS_OPENSSL_RESOLVE
  library.keep_loaded();  // the forwards point into it from now on
  return f;
}

// A throwing initialiser leaves the static uninitialised: the next call tries again.
const OpensslFunctions& openssl() {
  static const OpensslFunctions functions = open_openssl();
  return functions;
}

}  // namespace

}  // namespace ncs::transport

using ncs::transport::openssl;

extern "C" {

int ASN1_INTEGER_set_uint64(ASN1_INTEGER* a, uint64_t r) {
  return openssl().ASN1_INTEGER_set_uint64(a, r);
}
void BIO_free_all(BIO* a) { openssl().BIO_free_all(a); }
BIO* BIO_new_file(const char* filename, const char* mode) {
  return openssl().BIO_new_file(filename, mode);
}
BIO* BIO_new_mem_buf(const void* buf, int len) { return openssl().BIO_new_mem_buf(buf, len); }
int CRYPTO_memcmp(const void* in_a, const void* in_b, size_t len) {
  return openssl().CRYPTO_memcmp(in_a, in_b, len);
}
void ERR_error_string_n(unsigned long e, char* buf, size_t len) {
  openssl().ERR_error_string_n(e, buf, len);
}
unsigned long ERR_get_error(void) { return openssl().ERR_get_error(); }
void EVP_MAC_CTX_free(EVP_MAC_CTX* ctx) { openssl().EVP_MAC_CTX_free(ctx); }
EVP_MAC_CTX* EVP_MAC_CTX_new(EVP_MAC* mac) { return openssl().EVP_MAC_CTX_new(mac); }
EVP_MAC* EVP_MAC_fetch(OSSL_LIB_CTX* libctx, const char* algorithm, const char* properties) {
  return openssl().EVP_MAC_fetch(libctx, algorithm, properties);
}
int EVP_MAC_final(EVP_MAC_CTX* ctx, unsigned char* out, size_t* outl, size_t outsize) {
  return openssl().EVP_MAC_final(ctx, out, outl, outsize);
}
void EVP_MAC_free(EVP_MAC* mac) { openssl().EVP_MAC_free(mac); }
int EVP_MAC_init(EVP_MAC_CTX* ctx, const unsigned char* key, size_t keylen,
                 const OSSL_PARAM params[]) {
  return openssl().EVP_MAC_init(ctx, key, keylen, params);
}
int EVP_MAC_update(EVP_MAC_CTX* ctx, const unsigned char* data, size_t datalen) {
  return openssl().EVP_MAC_update(ctx, data, datalen);
}
// Variadic: its arguments after `type` depend on the type. ncs calls it only through
// EVP_EC_gen (type "EC", one curve name), so that is the one form forwarded.
EVP_PKEY* EVP_PKEY_Q_keygen(OSSL_LIB_CTX* libctx, const char* propq, const char* type, ...) {
  if (type == nullptr || std::strcmp(type, "EC") != 0)
    throw std::logic_error("EVP_PKEY_Q_keygen: ncs forwards only the \"EC\" form (EVP_EC_gen)");
  va_list args;
  va_start(args, type);
  char* curve = va_arg(args, char*);
  va_end(args);
  return openssl().EVP_PKEY_Q_keygen(libctx, propq, type, curve);
}
void EVP_PKEY_free(EVP_PKEY* pkey) { openssl().EVP_PKEY_free(pkey); }
const EVP_MD* EVP_sha256(void) { return openssl().EVP_sha256(); }
OSSL_PARAM OSSL_PARAM_construct_utf8_string(const char* key, char* buf, size_t bsize) {
  return openssl().OSSL_PARAM_construct_utf8_string(key, buf, bsize);
}
EVP_PKEY* PEM_read_bio_PrivateKey(BIO* out, EVP_PKEY** x, pem_password_cb* cb, void* u) {
  return openssl().PEM_read_bio_PrivateKey(out, x, cb, u);
}
X509* PEM_read_bio_X509(BIO* out, X509** x, pem_password_cb* cb, void* u) {
  return openssl().PEM_read_bio_X509(out, x, cb, u);
}
int PEM_write_bio_PrivateKey(BIO* out, const EVP_PKEY* x, const EVP_CIPHER* enc,
                             const unsigned char* kstr, int klen, pem_password_cb* cb, void* u) {
  return openssl().PEM_write_bio_PrivateKey(out, x, enc, kstr, klen, cb, u);
}
int PEM_write_bio_X509(BIO* out, const X509* x) { return openssl().PEM_write_bio_X509(out, x); }
void PKCS7_free(PKCS7* a) { openssl().PKCS7_free(a); }
PKCS7* PKCS7_sign(X509* signcert, EVP_PKEY* pkey, STACK_OF(X509) * certs, BIO* data, int flags) {
  return openssl().PKCS7_sign(signcert, pkey, certs, data, flags);
}
int RAND_bytes(unsigned char* buf, int num) { return openssl().RAND_bytes(buf, num); }
int SMIME_write_PKCS7(BIO* bio, PKCS7* p7, BIO* data, int flags) {
  return openssl().SMIME_write_PKCS7(bio, p7, data, flags);
}
X509_EXTENSION* X509V3_EXT_conf_nid(LHASH_OF(CONF_VALUE) * conf, X509V3_CTX* ctx, int ext_nid,
                                    const char* value) {
  return openssl().X509V3_EXT_conf_nid(conf, ctx, ext_nid, value);
}
void X509_EXTENSION_free(X509_EXTENSION* a) { openssl().X509_EXTENSION_free(a); }
int X509_NAME_add_entry_by_txt(X509_NAME* name, const char* field, int type,
                               const unsigned char* bytes, int len, int loc, int set) {
  return openssl().X509_NAME_add_entry_by_txt(name, field, type, bytes, len, loc, set);
}
int X509_add_ext(X509* x, X509_EXTENSION* ex, int loc) {
  return openssl().X509_add_ext(x, ex, loc);
}
void X509_free(X509* a) { openssl().X509_free(a); }
ASN1_INTEGER* X509_get_serialNumber(X509* x) { return openssl().X509_get_serialNumber(x); }
X509_NAME* X509_get_subject_name(const X509* a) { return openssl().X509_get_subject_name(a); }
ASN1_TIME* X509_getm_notAfter(const X509* x) { return openssl().X509_getm_notAfter(x); }
ASN1_TIME* X509_getm_notBefore(const X509* x) { return openssl().X509_getm_notBefore(x); }
ASN1_TIME* X509_gmtime_adj(ASN1_TIME* s, long adj) { return openssl().X509_gmtime_adj(s, adj); }
X509* X509_new(void) { return openssl().X509_new(); }
int X509_set_issuer_name(X509* x, const X509_NAME* name) {
  return openssl().X509_set_issuer_name(x, name);
}
int X509_set_pubkey(X509* x, EVP_PKEY* pkey) { return openssl().X509_set_pubkey(x, pkey); }
int X509_set_version(X509* x, long version) { return openssl().X509_set_version(x, version); }
int X509_sign(X509* x, EVP_PKEY* pkey, const EVP_MD* md) {
  return openssl().X509_sign(x, pkey, md);
}

}  // extern "C"
