//! `[deploy]` of `srtr.toml` (SPEC §6.1): the ROS 2 parameters file, the
//! node whose section holds the machine's parameters, and the ROS names of
//! those whose names differ. Read with the project file's [`Reader`], so
//! that its errors are like every other key's; what the names mean is
//! [`crate::deploy`]'s business (which imports this, never the other way).

use toml::de::DeValue;

use std::path::PathBuf;

use super::{ProjectError, Reader, Value, in_source_order};
use crate::span::Span;

/// `[deploy]` of `srtr.toml`: where the robot's parameters are.
#[derive(Clone, Debug, PartialEq)]
pub struct Deploy {
    /// The parameters file, resolved against the project's directory.
    pub file: PathBuf,
    /// The value of `file`.
    pub file_span: Span,
    /// The node whose parameters these are, as written: `attacker`,
    /// `/ns/attacker` or `/**`.
    pub node: String,
    /// The value of `node`.
    pub node_span: Span,
    /// `[deploy.names]`, in source order.
    pub names: Vec<DeployName>,
    /// The `[deploy]` header, or the inline table.
    pub span: Span,
}

/// One entry of `[deploy.names]`: RSM name = dotted ROS parameter name.
#[derive(Clone, Debug, PartialEq)]
pub struct DeployName {
    pub param: String,
    pub param_span: Span,
    pub ros: String,
    pub ros_span: Span,
}

impl Deploy {
    /// The ROS name of the machine parameter `param`.
    pub fn ros_name<'a>(&'a self, param: &'a str) -> &'a str {
        self.names
            .iter()
            .find(|n| n.param == param)
            .map_or(param, |n| n.ros.as_str())
    }
}

pub(crate) const DEPLOY_KEYS: [&str; 3] = ["file", "node", "names"];

impl Reader<'_> {
    pub(super) fn deploy(&self, value: &Value<'_>) -> Result<Deploy, ProjectError> {
        let table = self.table(value, "`deploy`")?;
        let mut file = None;
        let mut node = None;
        let mut names = Vec::new();
        for (key, entry) in in_source_order(table) {
            let span = Span::from(entry.span());
            match key.get_ref().as_ref() {
                "file" => {
                    let text = self.non_empty_string(
                        entry,
                        "`file` of `[deploy]`",
                        "the path of the ROS 2 parameters file",
                    )?;
                    file = Some((self.directory.join(text), span));
                }
                "node" => {
                    let text = self.non_empty_string(
                        entry,
                        "`node` of `[deploy]`",
                        "the node's name in the parameters file, or `/**`",
                    )?;
                    let valid = text.trim_matches('/').split('/').all(|part| {
                        !part.is_empty()
                            && part
                                .chars()
                                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '*' | '~'))
                    });
                    if !valid {
                        return Err(self.error(
                            entry.span(),
                            format!(
                                "`node` of `[deploy]` must be a ROS 2 node name (`attacker`, \
                                 `/ns/attacker`, or `/**`), found {}",
                                self.found(entry)
                            ),
                        ));
                    }
                    node = Some((text.to_owned(), span));
                }
                "names" => names = self.deploy_names(entry)?,
                _ => self.unknown_key(key, Some("`[deploy]`"), &DEPLOY_KEYS),
            }
        }
        let Some((file, file_span)) = file else {
            return Err(self.missing(
                value.span(),
                "missing key `file` in `[deploy]`, the path of the ROS 2 parameters file",
            ));
        };
        let Some((node, node_span)) = node else {
            return Err(self.missing(
                value.span(),
                "missing key `node` in `[deploy]`, the node's name in the parameters file",
            ));
        };
        Ok(Deploy {
            file,
            file_span,
            node,
            node_span,
            names,
            span: Span::from(value.span()),
        })
    }

    /// `[deploy.names]`: RSM name = dotted ROS parameter name.
    fn deploy_names(&self, value: &Value<'_>) -> Result<Vec<DeployName>, ProjectError> {
        let table = self.table(value, "`names` of `[deploy]`")?;
        let mut names: Vec<DeployName> = Vec::new();
        for (key, entry) in in_source_order(table) {
            let param = key.get_ref().as_ref();
            let what = format!("`{param}` in `[deploy.names]`");
            let ros = self.non_empty_string(entry, &what, "a dotted ROS parameter name")?;
            let valid = ros.split('.').all(|part| {
                !part.is_empty() && part.chars().all(|c| c.is_alphanumeric() || c == '_')
            });
            if !valid || !matches!(entry.get_ref(), DeValue::String(_)) {
                return Err(self.error(
                    entry.span(),
                    format!(
                        "{what} must be a dotted ROS parameter name (`kick.max_dist`), found {}",
                        self.found(entry)
                    ),
                ));
            }
            if let Some(other) = names.iter().find(|n| n.ros == ros) {
                return Err(self.error(
                    entry.span(),
                    format!(
                        "`{param}` and `{}` both name the ROS parameter `{ros}`",
                        other.param
                    ),
                ));
            }
            names.push(DeployName {
                param: param.to_owned(),
                param_span: Span::from(key.span()),
                ros: ros.to_owned(),
                ros_span: Span::from(entry.span()),
            });
        }
        Ok(names)
    }
}
