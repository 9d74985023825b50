//! One XML start tag of `modelDescription.xml`: its local name, attributes (unescaped) and line,
//! with typed attribute readers whose errors name the element, the attribute and the line.

use quick_xml::XmlVersion;
use quick_xml::events::BytesStart;

use super::ModelDescriptionError;

/// A start tag: local name, attributes (unescaped) and line.
pub(super) struct Element {
    pub name: String,
    attrs: Vec<(String, String)>,
    pub line: usize,
}

impl Element {
    pub fn read(tag: &BytesStart<'_>, line: usize) -> Result<Self, ModelDescriptionError> {
        let name = tag.local_name().as_ref().to_owned();
        let mut attrs = Vec::new();
        for attr in tag.attributes() {
            let attr = attr.map_err(|e| ModelDescriptionError::Xml {
                line,
                message: e.to_string(),
            })?;
            let key = attr.key.local_name().as_ref().to_owned();
            let value = attr
                .normalized_value(XmlVersion::Implicit1_0)
                .map_err(|e| ModelDescriptionError::Xml {
                    line,
                    message: e.to_string(),
                })?;
            attrs.push((key, value.into_owned()));
        }
        Ok(Self { name, attrs, line })
    }

    pub fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    pub fn string(&self, key: &str) -> Option<String> {
        self.get(key).map(str::to_owned)
    }

    pub fn required(&self, key: &str) -> Result<String, ModelDescriptionError> {
        self.string(key).ok_or_else(|| {
            ModelDescriptionError::rule(
                self.line,
                format!("<{}> lacks the required attribute {key}", self.name),
            )
        })
    }

    /// xs:boolean: "true"/"false"/"1"/"0".
    pub fn boolean(&self, key: &str, default: bool) -> Result<bool, ModelDescriptionError> {
        match self.get(key).map(str::trim) {
            None => Ok(default),
            Some("true" | "1") => Ok(true),
            Some("false" | "0") => Ok(false),
            Some(other) => Err(self.bad_value(key, other, "a boolean (true/false)")),
        }
    }

    pub fn number<T: std::str::FromStr>(
        &self,
        key: &str,
        what: &str,
    ) -> Result<Option<T>, ModelDescriptionError> {
        match self.get(key) {
            None => Ok(None),
            Some(text) => text
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| self.bad_value(key, text, what)),
        }
    }

    /// A whitespace-separated list of unsigned integers (`dependencies`).
    pub fn index_list(&self, key: &str) -> Result<Option<Vec<usize>>, ModelDescriptionError> {
        let Some(text) = self.get(key) else {
            return Ok(None);
        };
        text.split_whitespace()
            .map(|item| {
                item.parse()
                    .map_err(|_| self.bad_value(key, text, "a list of indices"))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }

    pub fn bad_value(&self, key: &str, value: &str, what: &str) -> ModelDescriptionError {
        ModelDescriptionError::rule(
            self.line,
            format!("<{}> attribute {key}=\"{value}\" is not {what}", self.name),
        )
    }
}
