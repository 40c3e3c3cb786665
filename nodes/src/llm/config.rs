//! Where the LLM is and how long to wait for it.
//!
//! Values come from, highest first: explicit settings (tree parameters or
//! CLI flags, as an [`LlmSettings`]), the environment (`CANOPY_LLM_URL`,
//! `CANOPY_LLM_MODEL`, the key in `CANOPY_LLM_API_KEY` or `OPENAI_API_KEY`,
//! `CANOPY_LLM_TIMEOUT_S` and `CANOPY_LLM_DEADLINE_S` for a slow local
//! model), then defaults. Without a URL there is no endpoint, and the callers fall
//! back to the deterministic policy.

use serde::Deserialize;
use std::time::Duration;

/// The model used when none is configured (the original stack's).
pub const DEFAULT_MODEL: &str = "gpt-4.1-2025-04-14";

/// Environment variable for the base URL.
pub const ENV_URL: &str = "CANOPY_LLM_URL";
/// Environment variable for the model name.
pub const ENV_MODEL: &str = "CANOPY_LLM_MODEL";
/// Environment variables for the API key, first match wins.
pub const ENV_KEYS: [&str; 2] = ["CANOPY_LLM_API_KEY", "OPENAI_API_KEY"];
/// Environment variable for [`LlmSettings::timeout_s`] (seconds).
pub const ENV_TIMEOUT: &str = "CANOPY_LLM_TIMEOUT_S";
/// Environment variable for [`LlmSettings::deadline_s`] (seconds).
pub const ENV_DEADLINE: &str = "CANOPY_LLM_DEADLINE_S";

/// An API key. It is only ever sent in the `Authorization` header: it has
/// no `Display` or `Serialize`, and its `Debug` prints `<redacted>`.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    /// A key, or `None` for an empty or blank string.
    pub fn new(s: impl Into<String>) -> Option<ApiKey> {
        let s = s.into();
        let t = s.trim();
        (!t.is_empty()).then(|| ApiKey(t.to_owned()))
    }

    /// The secret, for the request header only.
    pub(crate) fn expose(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ApiKey(<redacted>)")
    }
}

/// Partial settings, as tree parameters or CLI flags give them: every field
/// optional, unknown fields rejected. Times in seconds.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LlmSettings {
    /// Base URL, e.g. `https://api.openai.com/v1` or `http://localhost:11434/v1`.
    pub url: Option<String>,
    pub model: Option<String>,
    pub temperature: Option<f64>,
    pub connect_timeout_s: Option<f64>,
    /// Total time one HTTP attempt may take, body included.
    pub timeout_s: Option<f64>,
    pub max_retries: Option<u32>,
    pub backoff_base_s: Option<f64>,
    pub backoff_cap_s: Option<f64>,
    /// The longest `Retry-After` honoured; longer ones are cut to this.
    pub retry_after_cap_s: Option<f64>,
    /// The most one decision or order may wait, retries included.
    pub deadline_s: Option<f64>,
    pub max_tokens_decision: Option<u32>,
    pub max_tokens_order: Option<u32>,
    /// Send `response_format` (JSON Schema) with order requests. Some local
    /// servers reject it; the reply is validated either way.
    pub structured_output: Option<bool>,
}

impl LlmSettings {
    /// `self` with every field that `over` sets replaced by `over`'s.
    pub fn overlay(&self, over: &LlmSettings) -> LlmSettings {
        macro_rules! pick {
            ($($f:ident),*) => { LlmSettings { $($f: over.$f.clone().or_else(|| self.$f.clone()),)* } };
        }
        pick!(
            url,
            model,
            temperature,
            connect_timeout_s,
            timeout_s,
            max_retries,
            backoff_base_s,
            backoff_cap_s,
            retry_after_cap_s,
            deadline_s,
            max_tokens_decision,
            max_tokens_order,
            structured_output
        )
    }
}

/// A complete, checked configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct LlmConfig {
    /// Base URL without a trailing slash, user info or query string.
    pub base_url: String,
    /// The base URL's query string without `?` (e.g. `api-version=2024-06-01`
    /// for Azure OpenAI), sent with every request.
    pub query: Option<String>,
    pub model: String,
    pub api_key: Option<ApiKey>,
    pub temperature: f64,
    pub connect_timeout: Duration,
    pub request_timeout: Duration,
    pub max_retries: u32,
    pub backoff_base: Duration,
    pub backoff_cap: Duration,
    pub retry_after_cap: Duration,
    pub deadline: Duration,
    pub max_tokens_decision: u32,
    pub max_tokens_order: u32,
    pub structured_output: bool,
}

/// A setting that cannot be used. Messages name the setting, never the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LlmConfigError {
    #[error("LLM URL `{url}`: {reason}")]
    BadUrl { url: String, reason: String },
    #[error("LLM setting `{field}` = {value}: {reason}")]
    BadValue {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("LLM model name is empty")]
    EmptyModel,
    #[error("the API key contains characters not allowed in an HTTP header")]
    BadKey,
}

impl LlmConfig {
    /// Merges `settings` (CLI flags or tree parameters) over the process
    /// environment. `Ok(None)`: no URL anywhere, so no endpoint.
    pub fn from_env_and(settings: &LlmSettings) -> Result<Option<LlmConfig>, LlmConfigError> {
        LlmConfig::from_lookup(settings, |k| std::env::var(k).ok())
    }

    /// As [`LlmConfig::from_env_and`], reading the environment through
    /// `env` (tests pass a map).
    pub fn from_lookup(
        settings: &LlmSettings,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<Option<LlmConfig>, LlmConfigError> {
        let nonblank = |k: &str| env(k).filter(|v| !v.trim().is_empty());
        let url = settings.url.clone().or_else(|| nonblank(ENV_URL));
        let Some(url) = url else { return Ok(None) };
        let model = settings
            .model
            .clone()
            .or_else(|| nonblank(ENV_MODEL))
            .unwrap_or_else(|| DEFAULT_MODEL.to_owned());
        let api_key = ENV_KEYS.iter().find_map(|k| env(k).and_then(ApiKey::new));
        // A number of seconds from the environment, named by its variable
        // when it is bad.
        let secs = |k: &'static str| -> Result<Option<f64>, LlmConfigError> {
            let Some(v) = nonblank(k) else {
                return Ok(None);
            };
            match v.trim().parse::<f64>() {
                Ok(x) if x.is_finite() && x > 0.0 && x <= 3600.0 => Ok(Some(x)),
                _ => Err(LlmConfigError::BadValue {
                    field: k,
                    value: v.clone(),
                    reason: "must be a number of seconds within (0, 3600]",
                }),
            }
        };
        let from_env = LlmSettings {
            timeout_s: secs(ENV_TIMEOUT)?,
            deadline_s: secs(ENV_DEADLINE)?,
            ..LlmSettings::default()
        };
        let settings = from_env.overlay(settings);
        LlmConfig::build(&url, &model, api_key, &settings).map(Some)
    }

    /// A configuration for `url` and `model` with `settings` over the
    /// defaults (the environment is not read).
    pub fn build(
        url: &str,
        model: &str,
        api_key: Option<ApiKey>,
        settings: &LlmSettings,
    ) -> Result<LlmConfig, LlmConfigError> {
        let (base_url, query) = normalise_url(url)?;
        let model = model.trim().to_owned();
        if model.is_empty() {
            return Err(LlmConfigError::EmptyModel);
        }
        if let Some(k) = &api_key {
            if reqwest::header::HeaderValue::from_str(&format!("Bearer {}", k.expose())).is_err() {
                return Err(LlmConfigError::BadKey);
            }
        }
        let s = settings;
        let temperature = s.temperature.unwrap_or(0.0);
        if !(0.0..=2.0).contains(&temperature) {
            return Err(LlmConfigError::BadValue {
                field: "temperature",
                value: temperature.to_string(),
                reason: "must be within 0..=2",
            });
        }
        let secs = |field: &'static str, v: Option<f64>, default: f64, allow_zero: bool| {
            let v = v.unwrap_or(default);
            if !v.is_finite() || v < 0.0 || (!allow_zero && v == 0.0) || v > 3600.0 {
                return Err(LlmConfigError::BadValue {
                    field,
                    value: v.to_string(),
                    reason: if allow_zero {
                        "must be a number of seconds within 0..=3600"
                    } else {
                        "must be a number of seconds within (0, 3600]"
                    },
                });
            }
            Ok(Duration::from_secs_f64(v))
        };
        let tokens = |field: &'static str, v: Option<u32>, default: u32| {
            let v = v.unwrap_or(default);
            if v == 0 {
                return Err(LlmConfigError::BadValue {
                    field,
                    value: v.to_string(),
                    reason: "must be at least 1",
                });
            }
            Ok(v)
        };
        let max_retries = s.max_retries.unwrap_or(2);
        if max_retries > 10 {
            return Err(LlmConfigError::BadValue {
                field: "max_retries",
                value: max_retries.to_string(),
                reason: "must be at most 10",
            });
        }
        Ok(LlmConfig {
            base_url,
            query,
            model,
            api_key,
            temperature,
            connect_timeout: secs("connect_timeout_s", s.connect_timeout_s, 3.0, false)?,
            request_timeout: secs("timeout_s", s.timeout_s, 10.0, false)?,
            max_retries,
            backoff_base: secs("backoff_base_s", s.backoff_base_s, 0.25, true)?,
            backoff_cap: secs("backoff_cap_s", s.backoff_cap_s, 2.0, true)?,
            retry_after_cap: secs("retry_after_cap_s", s.retry_after_cap_s, 5.0, true)?,
            deadline: secs("deadline_s", s.deadline_s, 20.0, false)?,
            max_tokens_decision: tokens("max_tokens_decision", s.max_tokens_decision, 16)?,
            max_tokens_order: tokens("max_tokens_order", s.max_tokens_order, 128)?,
            structured_output: s.structured_output.unwrap_or(true),
        })
    }

    /// `POST` target: `{base}/chat/completions`, then the base URL's query.
    pub fn endpoint(&self) -> String {
        match &self.query {
            Some(q) => format!("{}/chat/completions?{q}", self.base_url),
            None => format!("{}/chat/completions", self.base_url),
        }
    }

    /// [`LlmConfig::endpoint`] for logs and messages: the values of query
    /// parameters that could hold a secret (`key`, `token`, `secret`,
    /// `password`, `sig`, `auth` in the name) read `<redacted>`.
    pub fn endpoint_for_log(&self) -> String {
        let Some(q) = &self.query else {
            return self.endpoint();
        };
        let shown: Vec<String> = q
            .split('&')
            .map(|pair| {
                let (k, v) = pair.split_once('=').unwrap_or((pair, ""));
                let lk = k.to_ascii_lowercase();
                let secret = ["key", "token", "secret", "password", "sig", "auth"]
                    .iter()
                    .any(|w| lk.contains(w));
                if secret && !v.is_empty() {
                    format!("{k}=<redacted>")
                } else {
                    pair.to_owned()
                }
            })
            .collect();
        format!("{}/chat/completions?{}", self.base_url, shown.join("&"))
    }

    /// The delay before retry `attempt` (0-based): `base * 2^attempt`,
    /// capped. No jitter, so runs stay reproducible.
    pub fn backoff(&self, attempt: u32) -> Duration {
        let factor = 2u32.saturating_pow(attempt.min(16));
        self.backoff_base
            .saturating_mul(factor)
            .min(self.backoff_cap)
    }
}

/// Checks the scheme, drops user info, a fragment, a trailing slash and a
/// trailing `/chat/completions` (users paste either form); keeps the query
/// string apart (returned second) so the path can be appended before it.
fn normalise_url(url: &str) -> Result<(String, Option<String>), LlmConfigError> {
    let trimmed = url.trim();
    let mut u = reqwest::Url::parse(trimmed).map_err(|e| LlmConfigError::BadUrl {
        url: redact_userinfo(trimmed),
        reason: e.to_string(),
    })?;
    if u.scheme() != "http" && u.scheme() != "https" {
        return Err(LlmConfigError::BadUrl {
            url: redact_userinfo(trimmed),
            reason: "the scheme must be http or https".into(),
        });
    }
    if u.host_str().is_none() {
        return Err(LlmConfigError::BadUrl {
            url: redact_userinfo(trimmed),
            reason: "no host".into(),
        });
    }
    // User info could hold a secret; it is never needed for these APIs.
    let _ = u.set_username("");
    let _ = u.set_password(None);
    let query = u.query().filter(|q| !q.is_empty()).map(str::to_owned);
    u.set_query(None);
    u.set_fragment(None);
    let s = u.as_str().trim_end_matches('/').to_owned();
    let base = s.strip_suffix("/chat/completions").unwrap_or(&s).to_owned();
    Ok((base, query))
}

/// `scheme://user:pass@host` → `scheme://<redacted>@host`: a URL as given
/// by a user, safe to print or to record in a trace header.
pub fn redact_userinfo(s: &str) -> String {
    match (s.find("://"), s.find('@')) {
        (Some(a), Some(b)) if b > a => format!("{}<redacted>{}", &s[..a + 3], &s[b..]),
        _ => s.to_owned(),
    }
}
