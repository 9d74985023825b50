//! The FMI 2.0 `modelDescription.xml` of a [`Description`].

use super::{Description, Kind, escape};

impl Description<'_> {
    pub fn fmi2_xml(&self) -> String {
        let mut x = String::new();
        self.prologue(&mut x);
        self.fmi2_header(&mut x);
        self.definitions(&mut x, "", "status fmi2");
        x.push_str("  <ModelVariables>\n");
        for (i, v) in self.variables.iter().enumerate() {
            let initial = v
                .initial
                .map(|s| format!(" initial=\"{s}\""))
                .unwrap_or_default();
            // A choice is an Integer code here; its values are listed in the description.
            let (type_name, description) = match v.element.kind {
                Kind::Real => ("Real", v.description.clone()),
                Kind::Integer => ("Integer", v.description.clone()),
                Kind::Boolean => ("Boolean", v.description.clone()),
                Kind::Enumeration(name) => match self.enumeration(name) {
                    Some(e) => ("Integer", format!("{}; {}", v.description, e.codes())),
                    None => ("Integer", v.description.clone()),
                },
            };
            x.push_str(&format!(
                "    <!-- index {} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" \
                 description=\"{}\" causality=\"{}\" variability=\"{}\"{initial}>\n      \
                 <{type_name}{}/>\n    </ScalarVariable>\n",
                i + 1,
                escape(&v.name),
                v.value_reference,
                escape(&description),
                v.causality,
                v.variability,
                v.element.attributes()
            ));
        }
        x.push_str("  </ModelVariables>\n");
        self.fmi2_model_structure(&mut x);
        x
    }

    fn fmi2_header(&self, x: &mut String) {
        x.push_str(&format!(
            "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"{}\" guid=\"{}\"\n  \
             description=\"{}\"\n  \
             generationTool=\"hess-sic {} {}\" version=\"{}\" variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n",
            self.model_name,
            self.guid,
            escape(self.description),
            self.tool,
            self.version,
            self.version
        ));
        x.push_str(&format!(
            "  <CoSimulation modelIdentifier=\"{}\" needsExecutionTool=\"false\" \
             canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\" \
             maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\" canBeInstantiatedOnlyOncePerProcess=\"false\" \
             canNotUseMemoryManagementFunctions=\"true\" canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" \
             providesDirectionalDerivative=\"false\"/>\n",
            self.model_identifier
        ));
    }

    fn fmi2_model_structure(&self, x: &mut String) {
        x.push_str("  <ModelStructure>\n    <Outputs>\n");
        for o in &self.outputs {
            let deps = self.dependencies(o, |k| k.to_string());
            x.push_str(&format!("      <Unknown index=\"{}\"{deps}/>\n", o.index));
        }
        x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
        // Every output is `initial="calculated"`; without a `dependencies` attribute each
        // depends on all knowns (inputs and exact parameters).
        for o in &self.outputs {
            x.push_str(&format!("      <Unknown index=\"{}\"/>\n", o.index));
        }
        x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    }
}
