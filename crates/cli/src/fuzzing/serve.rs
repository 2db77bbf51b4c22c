//! The service's parsers (request bodies, multipart, JSON lifting, image decoding).
